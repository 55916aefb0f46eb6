"""`steady`: an experienced, tireless user, built from phri-data's rational human.

A `HumanFactory` is any callable ``factory(**overrides) -> HumanModel`` whose keyword overrides
are `HumanParams` fields (``phri record --human-param KEY=VALUE`` passes them, and a recorded
session is re-simulated from its ``params_dict()``). The built-in presets are the
`RationalHuman` with other parameters; so is this one. Against `rational` it

* hardly wavers: force noise 1 N (2), torque noise 0.1 N·m (0.2), β = 50 (20);
* never tires: fatigue_rate 0 and threshold_growth 0 (0.03 each);
* holds on: while the robot resists it pushes harder, k_i = 0.5 /s (0, a pure spring),
  for up to 3 s (2 s).

Everything else (reaction delay, thresholds, stiffness, the 40 N bound) is `rational`'s.
"""

from __future__ import annotations

from typing import Final

from phri_data.humans import HumanParams, RationalHuman, preset_params

NAME: Final = "steady"
"""The registry name (the entry point in pyproject.toml)."""

STEADY: Final[HumanParams] = preset_params("rational").replace(
    force_noise_N=1.0,
    torque_noise_Nm=0.1,
    beta=50.0,
    fatigue_rate=0.0,
    threshold_growth=0.0,
    integral_gain_1_s=0.5,
    max_push_s=3.0,
)


def steady_human(**overrides: float | int | str) -> RationalHuman:
    """Experienced and tireless: low noise, no fatigue, pushes harder while the robot resists.

    `phri list humans` shows this line; overrides are `HumanParams` fields."""
    return RationalHuman(STEADY.replace(**overrides), name=NAME)
