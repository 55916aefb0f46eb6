"""Named presets of the rational human (B-Pref's teachers where they fit, plus `novice`).

All presets are `RationalHuman` with different `HumanParams`; each differs from `rational`
(the `HumanParams` defaults) only in the fields listed here:

- ``oracle``: reaction_delay_s=0.1, force_noise_N=0, torque_noise_Nm=0, beta=1e4,
  fatigue_rate=0, threshold_growth=0 — noise-free, tireless, (practically) always the best push.
- ``stochastic``: beta=1, force_noise_N=6 N, torque_noise_Nm=0.6 N·m, noise_corr_s=0.1 s.
- ``myopic``: max_lookahead_s=0.1 s, n_lookahead=2 (only corrects toward the next 0.1 s of its
  path, never further ahead).
- ``mistake``: mistake_prob=0.25 — a quarter of the corrections push away from the path.
- ``lazy``: pos_threshold_m=0.1 m, rot_threshold_rad=0.6 rad, stiffness_N_m=80 N/m,
  damping_N_s_m=20, rot_stiffness_Nm_rad=4, max_force_N=20 N, max_torque_Nm=2 N·m,
  max_push_s=0.5 s, refractory_s=1.5 s, fatigue_rate=0.1 — reacts late, pushes weakly and briefly.
- ``novice``: reaction_delay_s=0.35 s, pos_threshold_m=0.08 m, rot_threshold_rad=0.5 rad,
  force_noise_N=5 N, torque_noise_Nm=0.5 N·m, beta=5, ramp_s=0.1 s — slow, noisy and late.
- ``corl2017``: fitted by ``phri calibrate`` to the CoRL 2017 participants (condition A, cup,
  table and laptop; learner none under the ``corl2017`` profile). Its values are the file
  ``phri_data/humans/calibrated/corl2017.json``, whose ``calibration`` section records the
  sessions fitted, the loss, every real-vs-simulated distance and the package versions.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from importlib.resources import files
from typing import Final

from phri_data.errors import HumanModelError
from phri_data.humans.params import HumanParams
from phri_data.humans.params_file import HumanParamsFile, parse_human_params_doc
from phri_data.humans.rational import RationalHuman

RATIONAL: Final = HumanParams()
ORACLE: Final = RATIONAL.replace(
    reaction_delay_s=0.1,
    force_noise_N=0.0,
    torque_noise_Nm=0.0,
    beta=1e4,
    fatigue_rate=0.0,
    threshold_growth=0.0,
)
STOCHASTIC: Final = RATIONAL.replace(
    beta=1.0, force_noise_N=6.0, torque_noise_Nm=0.6, noise_corr_s=0.1
)
MYOPIC: Final = RATIONAL.replace(max_lookahead_s=0.1, n_lookahead=2)
MISTAKE: Final = RATIONAL.replace(mistake_prob=0.25)
LAZY: Final = RATIONAL.replace(
    pos_threshold_m=0.1,
    rot_threshold_rad=0.6,
    stiffness_N_m=80.0,
    damping_N_s_m=20.0,
    rot_stiffness_Nm_rad=4.0,
    max_force_N=20.0,
    max_torque_Nm=2.0,
    max_push_s=0.5,
    refractory_s=1.5,
    fatigue_rate=0.1,
)
NOVICE: Final = RATIONAL.replace(
    reaction_delay_s=0.35,
    pos_threshold_m=0.08,
    rot_threshold_rad=0.5,
    force_noise_N=5.0,
    torque_noise_Nm=0.5,
    beta=5.0,
    ramp_s=0.1,
)


def calibrated_file(name: str) -> HumanParamsFile:
    """The shipped human-parameter file of calibrated preset `name`
    (``phri_data/humans/calibrated/<name>.json``)."""
    resource = files("phri_data.humans") / "calibrated" / f"{name}.json"
    doc = parse_human_params_doc(
        json.loads(resource.read_text(encoding="utf-8")), str(resource), check_model=False
    )
    if doc.model != "rational":
        raise HumanModelError(f"{resource}: model {doc.model!r}; calibrated presets are rational")
    return doc


CORL2017: Final = RATIONAL.replace(**calibrated_file("corl2017").params)

PRESETS: Final[tuple[tuple[str, HumanParams], ...]] = (
    ("rational", RATIONAL),
    ("oracle", ORACLE),
    ("stochastic", STOCHASTIC),
    ("myopic", MYOPIC),
    ("mistake", MISTAKE),
    ("lazy", LAZY),
    ("novice", NOVICE),
    ("corl2017", CORL2017),
)


def preset_params(name: str) -> HumanParams:
    """The `HumanParams` of a built-in preset; unknown names raise `HumanModelError`."""
    table = dict(PRESETS)
    if name not in table:
        raise HumanModelError(f"unknown human preset {name!r}; valid: {', '.join(sorted(table))}")
    return table[name]


def make_factory(name: str, base: HumanParams) -> Callable[..., RationalHuman]:
    """``factory(**overrides) -> RationalHuman`` for preset `name` (overrides are validated)."""

    def factory(**overrides: float | int | str) -> RationalHuman:
        return RationalHuman(base.replace(**overrides), name=name)

    factory.__name__ = f"{name}_human"
    factory.__doc__ = f"The {name!r} simulated human; keyword overrides of HumanParams fields."
    return factory


RATIONAL_HUMAN: Final = make_factory("rational", RATIONAL)
ORACLE_HUMAN: Final = make_factory("oracle", ORACLE)
STOCHASTIC_HUMAN: Final = make_factory("stochastic", STOCHASTIC)
MYOPIC_HUMAN: Final = make_factory("myopic", MYOPIC)
MISTAKE_HUMAN: Final = make_factory("mistake", MISTAKE)
LAZY_HUMAN: Final = make_factory("lazy", LAZY)
NOVICE_HUMAN: Final = make_factory("novice", NOVICE)
CORL2017_HUMAN: Final = make_factory("corl2017", CORL2017)
"""The factories of the `PRESETS`, which `phri_data.humans` registers by reference."""
