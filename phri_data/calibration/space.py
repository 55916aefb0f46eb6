"""What a calibration fits: the human parameters, their ranges and scales (`FIT_RANGES`).

The optimiser works on the unit cube: coordinate u ∈ [0, 1] of a parameter maps to its value
linearly (``log=False``) or geometrically (``log=True``: low · (high/low)^u), so that a step of
the optimiser means the same relative change across a range of one or two decades.

Ranges: wide enough to hold both the uncalibrated `rational` defaults and what the study logs
show (pushes of 1–10 N·m at single joints, 1–2 s corrections, 4–8 per session), and inside the
`HumanParams` validity ranges.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import ConfigError

Array = NDArray[np.float64]


MIN_FITTED: Final = 2
"""CMA-ES (pycma) does not run on a single parameter."""


@dataclass(frozen=True)
class FitRange:
    """One fitted `HumanParams` field: name, range [low, high] (its unit) and scale."""

    name: str
    low: float
    high: float
    log: bool

    def value(self, u: float) -> float:
        """The parameter value at unit coordinate u ∈ [0, 1] (clipped)."""
        u = min(max(float(u), 0.0), 1.0)
        if self.log:
            return float(self.low * (self.high / self.low) ** u)
        return self.low + (self.high - self.low) * u

    def unit(self, value: float) -> float:
        """Inverse of `value` (clipped to [0, 1])."""
        v = min(max(float(value), self.low), self.high)
        if self.log:
            return math.log(v / self.low) / math.log(self.high / self.low)
        return (v - self.low) / (self.high - self.low)


FIT_RANGES: Final = (
    FitRange("reaction_delay_s", 0.1, 0.8, log=False),
    FitRange("pos_threshold_m", 0.02, 0.2, log=True),
    FitRange("rot_threshold_rad", 0.1, 1.0, log=True),
    FitRange("max_push_s", 0.3, 4.0, log=True),
    FitRange("refractory_s", 0.05, 3.0, log=True),
    FitRange("stiffness_N_m", 30.0, 400.0, log=True),
    FitRange("max_force_N", 2.0, 40.0, log=True),
    FitRange("max_torque_Nm", 0.3, 4.0, log=True),
    FitRange("integral_gain_1_s", 0.0, 5.0, log=False),
    FitRange("force_noise_N", 0.1, 5.0, log=True),
    FitRange("beta", 1.0, 100.0, log=True),
    FitRange("fatigue_rate", 0.0, 0.8, log=False),
    FitRange("threshold_growth", 0.0, 0.5, log=False),
    FitRange("participant_spread", 0.0, 1.5, log=False),
    FitRange("acceptance", 0.0, 1.0, log=False),
)
"""The default fit: reaction delay, thresholds, push and pause lengths, stiffness, force and
torque limits, the integral part of a push, noise, rationality (β), fatigue (weaker pushes,
later onsets), the spread of participants and how far a person accepts a path other than
their own that is no worse by their objective (``acceptance``). The first fit on the CoRL 2017
logs ran into the upper ends of the delay (0.5 s) and fatigue (0.5) ranges, hence 0.8."""


def fit_space(
    names: Sequence[str] | None, model_params: Mapping[str, object]
) -> tuple[FitRange, ...]:
    """The ranges of `names` (None: all of `FIT_RANGES`), each of which the human model must
    have among its parameters; ConfigError naming the bad name otherwise."""
    table = {r.name: r for r in FIT_RANGES}
    chosen = list(table) if names is None else list(names)
    if not chosen:
        raise ConfigError("--fit: name at least one parameter")
    for name in chosen:
        if name not in table:
            raise ConfigError(f"--fit {name!r}: no fit range; fittable: {', '.join(table)}")
    missing = [n for n in chosen if n not in model_params]
    if missing:
        model = model_params.get("model", "?")
        raise ConfigError(
            f"human model {model!r} has no fittable parameter {', '.join(missing)} "
            f"(fittable: {', '.join(table)})"
        )
    if len(set(chosen)) != len(chosen):
        raise ConfigError(f"--fit names a parameter twice: {', '.join(chosen)}")
    if len(chosen) < MIN_FITTED:
        raise ConfigError(
            f"--fit {','.join(chosen)}: CMA-ES needs at least {MIN_FITTED} parameters "
            "(cma does not run in one dimension)"
        )
    return tuple(table[n] for n in chosen)


def values_of(space: Sequence[FitRange], u: Array) -> dict[str, float]:
    """Parameter values {name: value} at unit coordinates u (D,)."""
    return {r.name: r.value(float(x)) for r, x in zip(space, u, strict=True)}
