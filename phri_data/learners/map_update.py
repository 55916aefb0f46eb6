"""`map`: online MAP update of the objective weights (Bajcsy, Losey, O'Malley, Dragan, CoRL 2017).

At every interaction sample with sensed human torque u_H (7,) N·m:

1. deform the current plan, ξ_H = ξ_R + μ H u_H over n = 5 waypoints
   (`phri_data.planning.deformation`), the window and ξ_R chosen by the context's learner
   profile (`phri_data.learners.profiles`: ``dense`` the rest of the plan after the current
   state, ``corl2017`` the study's index rule on its upsampled plan, no update past its end);
2. update in this package's cost form (the planner minimises θᵀΦ), exactly as the study code:
   θ ← θ − α (Φ(ξ_H) − Φ(ξ_R)), with the efficiency weight fixed at 1 and the task weights
   clipped to [θ_min, θ_max] of the profile ([0, θ_max] for both profiles);
3. replan under the new θ (``dense``: from the current (t, q); ``corl2017``: from the fixed
   start, warm-started from the previous plan).

Defaults are the study's: α = task.update_gain (2 cup, 2 table, 100 laptop), clip [0, θ_max]
(1, 1, 10), n = 5 deformation waypoints. The deformation step ``mu`` (None) is the profile's:
``corl2017`` the study's 0.01; ``dense`` μ = 0.002 rad/(N·m) (`SIM_MU_RAD_PER_NM`), a fifth
of the study's 0.01: our interaction sample is the 100 ms mean of τ_H, which for the simulated
humans is larger than the Jaco's per-sample readings, and with 0.01 one sample already saturates
the weight and corrections oscillate it (undo counts).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from phri_data.errors import LearnerError
from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.learners.settings import check_int_range, is_number
from phri_data.planning.trajectory import Trajectory

SIM_MU_RAD_PER_NM = 0.002
"""Deformation step μ used by default in simulation (see the module docstring)."""
MAX_MU_RAD_PER_NM = 0.1
"""Largest μ accepted: ten times the study's 0.01, where one 8 N·m threshold sample already
moves the next waypoints by ~0.8 rad."""
MAX_N_DEFORM = 100
"""Largest deformation window (waypoints; a study plan has 31 and the window stops at the goal):
`deformation_vector` solves an n × n system at every interaction sample, O(n³)."""


def check_deformation_settings(name: str, mu: float | None, n_deform: int) -> None:
    """Raise `LearnerError` naming the learner, parameter and value for a bad μ or n
    (μ None: the learner profile's step, always valid)."""
    if mu is not None and not (is_number(mu) and 0 < mu <= MAX_MU_RAD_PER_NM):  # NaN fails
        raise LearnerError(
            f"{name}: deformation step mu must be in (0, {MAX_MU_RAD_PER_NM}] rad/(N·m), got {mu!r}"
        )
    check_int_range(name, "n_deform", n_deform, 1, MAX_N_DEFORM)


def correction_feature_change(
    context: LearnerContext,
    plan: Trajectory,
    obs: Observation,
    mu: float | None,
    n_deform: int,
) -> tuple[Trajectory, Array] | None:
    """The deformed plan ξ_H and ΔΦ = Φ(ξ_H) − Φ(ξ_R) (F,) of one interacting sample under the
    context's profile rule (``context.deform``; mu None: the profile's μ), or None when the
    profile makes no update (no free waypoint left, end of the study plan).
    Shared by every deformation-based learner."""
    step = context.mu_rad_per_nm if mu is None else mu
    deformed = context.deform(plan, obs, step, n_deform)
    if deformed is None:
        return None
    xi_r, xi_h = deformed
    return xi_h, context.features(xi_h.waypoints_rad) - context.features(xi_r)


class MapLearner:
    """Online MAP weight update from physical corrections (condition B of CoRL 2017)."""

    name = "map"

    def __init__(self, mu: float | None = None, n_deform: int = 5) -> None:
        check_deformation_settings(self.name, mu, n_deform)
        self.mu = mu
        self.n_deform = n_deform
        self.theta_: Array | None = None
        self.plan_version_ = 0
        self.deformed_: Trajectory | None = None
        self._context: LearnerContext | None = None
        self._plan: Trajectory | None = None

    def applies_to(self, task_kind: str) -> bool:
        return task_kind == "objective"

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        """Episode 0 starts from θ0; a later episode from the θ̂ the last one ended with."""
        self._context = context
        if context.episode == 0 or self.theta_ is None:
            self.theta_ = np.array(context.theta0, dtype=np.float64)
        self._plan = context.plan(self.theta_, None, 0.0)
        self.plan_version_ = 1
        self.deformed_ = None

    def observe(self, obs: Observation) -> None:
        if not obs.interacting:
            return
        context, plan, theta = self._require()
        change = correction_feature_change(context, plan, obs, self.mu, self.n_deform)
        if change is None:
            return
        self.deformed_, delta_phi = change
        updated = theta - context.update_gain * delta_phi
        updated[0] = context.theta0[0]
        self.theta_ = np.clip(updated, context.theta_min, context.theta_max)
        self._plan = context.plan(self.theta_, obs.q_rad, obs.t_s, plan)
        self.plan_version_ += 1

    def plan(self) -> Trajectory:
        return self._require()[1]

    def act(self, obs: Observation) -> Array | None:
        return None

    def state_dict(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "mu": self._mu(),
            "n_deform": self.n_deform,
            "theta": None if self.theta_ is None else [float(v) for v in self.theta_],
        }

    def _mu(self) -> float | None:
        """μ in use: the setting, else the profile's once reset."""
        if self.mu is None and self._context is not None:
            return self._context.mu_rad_per_nm
        return self.mu

    def _require(self) -> tuple[LearnerContext, Trajectory, Array]:
        if self._context is None or self._plan is None or self.theta_ is None:
            raise LearnerError(f"learner {self.name!r} used before reset()")
        return self._context, self._plan, self.theta_
