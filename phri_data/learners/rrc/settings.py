"""`rrc`'s settings: defaults with their sources, and the checks of ``--learner-param`` values.

β are rationalities per cost unit (the cost θᵀΦ of a trajectory, feature units times weight):

* ``beta_comparison`` = 1: APReL's ``SoftmaxUser`` default ``beta`` (Bıyık, Talati & Sadigh,
  HRI 2022, aprel/learning/user_models.py);
* ``beta_demonstration`` = 1: APReL's ``beta_D`` default (same file);
* ``beta_estop`` = 1: Jeon, Milli & Dragan (NeurIPS 2020) give no value; APReL's unit
  rationality;
* ``beta_correction`` = None: qmdp's per-feature β_i = 12 α_i / θ_max,i² (24 cup/table, 12
  laptop/human; `phri_data.learners.qmdp`), the rationality at which one correction moves a
  belief of a uniform one's spread by map's step (Bajcsy et al., CoRL 2017): to first order in
  ΔΦ the correction likelihood is qmdp's Laplace form (the alternatives' mean scale s is ≈ 0).
  A float: one β for every feature.

The teacher (`phri_data.humans.teacher`) answers with the same three β = 1 by default.

Sample sizes: ``n_samples`` = 64 alternatives per correction (scales s of its push) and per
demonstration; one choice set per correction, so 65 feature evaluations (~20 ms). A finite C
bounds the evidence of one choice by log |C|; on three simulated sessions per study task
(cup, table, laptop, seeds 0-2) the final θ̂ at 64 is within 0.11 θ_max of that at 256, at
16 up to 0.73 θ_max off (table, seed 1);
``n_candidates`` = 6 comparison candidates (plans under grid weights, cached: at most one plan
per grid point); ``demo_step_rad`` = 0.1 rad, the push that shapes a demonstration's
alternative: the teacher's ``demo_deform_rad``, about two 100 ms samples of a 25 N·m
correction under the dense profile's μ = 0.002 rad/(N·m). qmdp's ``n_grid`` = 11,
``switch_prob`` = 0.1, ``replan_tol`` = 0.01; map's ``mu`` (the profile's) and
``n_deform`` = 5.
"""

from __future__ import annotations

import math
from typing import Final

from phri_data.errors import LearnerError
from phri_data.learners.map_update import check_deformation_settings
from phri_data.learners.qmdp import MAX_BETA, MAX_GRID_POINTS
from phri_data.learners.rrc.belief import PRIORS
from phri_data.learners.rrc.query import QUERY_RULES
from phri_data.learners.settings import check_int_range, is_number

DEFAULT_BETA_COMPARISON: Final = 1.0
DEFAULT_BETA_DEMONSTRATION: Final = 1.0
DEFAULT_BETA_ESTOP: Final = 1.0
DEFAULT_N_SAMPLES: Final = 64
DEFAULT_N_CANDIDATES: Final = 6
DEFAULT_DEMO_STEP_RAD: Final = 0.1
MAX_N_SAMPLES: Final = 10_000
"""Largest C of one correction or demonstration: each alternative is one deformation and
one Φ."""
MAX_DEMO_STEP_RAD: Final = math.pi


def check_beta(name: str, value: object, optional: bool = False) -> None:
    """Raise `LearnerError` unless value is in (0, MAX_BETA] (or None when optional)."""
    if value is None and optional:
        return
    if not (is_number(value) and 0 < value <= MAX_BETA):  # type: ignore[operator]
        allowed = " (or None)" if optional else ""
        raise LearnerError(f"rrc: {name} must be in (0, {MAX_BETA:g}]{allowed}, got {value!r}")


def check_settings(
    *,
    beta_correction: float | None,
    beta_comparison: float,
    beta_demonstration: float,
    beta_estop: float,
    n_samples: int,
    query: str,
    n_grid: int,
    prior: str,
    switch_prob: float,
    replan_tol: float,
    n_candidates: int,
    demo_step_rad: float,
    mu: float | None,
    n_deform: int,
) -> None:
    """Raise `LearnerError` naming the setting and value for the first bad one."""
    check_beta("beta_correction", beta_correction, optional=True)
    check_beta("beta_comparison", beta_comparison)
    check_beta("beta_demonstration", beta_demonstration)
    check_beta("beta_estop", beta_estop)
    check_int_range("rrc", "n_samples", n_samples, 1, MAX_N_SAMPLES)
    check_int_range("rrc", "n_grid", n_grid, 2, MAX_GRID_POINTS)
    check_int_range("rrc", "n_candidates", n_candidates, 2, MAX_GRID_POINTS)
    check_deformation_settings("rrc", mu, n_deform)
    if query not in QUERY_RULES:
        raise LearnerError(f"rrc: query must be one of {', '.join(QUERY_RULES)}, got {query!r}")
    if prior not in PRIORS:
        raise LearnerError(f"rrc: prior must be one of {', '.join(PRIORS)}, got {prior!r}")
    if not (is_number(switch_prob) and 0.0 <= switch_prob <= 1.0):
        raise LearnerError(f"rrc: switch_prob must be in [0, 1], got {switch_prob!r}")
    if prior == "point-mass" and switch_prob == 0.0:
        raise LearnerError(
            "rrc: switch_prob 0 with prior point-mass never moves the belief; "
            "use switch_prob > 0 or prior=uniform"
        )
    if not (is_number(replan_tol) and 0.0 <= replan_tol < math.inf):
        raise LearnerError(f"rrc: replan_tol must be finite and >= 0, got {replan_tol!r}")
    if not (is_number(demo_step_rad) and 0.0 < demo_step_rad <= MAX_DEMO_STEP_RAD):
        raise LearnerError(
            f"rrc: demo_step_rad must be in (0, {MAX_DEMO_STEP_RAD:.4f}] rad, got {demo_step_rad!r}"
        )
