"""Simulated humans (registry `HUMANS`), hand motion and the Kalman hand predictor.

>>> from phri_data.humans import HUMANS
>>> human = HUMANS.get("rational")(max_force_N=30.0)

Registered here, explicitly, each by reference (`phri_data.humans.presets` is imported on the
first ``HUMANS.get``; `phri list humans` imports no model) with the summary that `phri list
humans` prints: rational, oracle, stochastic, myopic, mistake, lazy, novice, corl2017 (see
`presets`). The classes and helpers below are imported on first use too (``from
phri_data.humans import HandPredictor`` works as before).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from phri_data.humans.registry import HUMANS, human_from_params
from phri_data.registry import lazy_attributes

if TYPE_CHECKING:
    from phri_data.humans.base import HumanFactory, HumanModel, check_ee_block, in_contact
    from phri_data.humans.hand import HandMotion, HandParams
    from phri_data.humans.kalman import HandPredictor
    from phri_data.humans.params import HumanParams, sample_participant
    from phri_data.humans.path import PathSampler, PreferredPath
    from phri_data.humans.presets import PRESETS, make_factory, preset_params
    from phri_data.humans.rational import RationalHuman

_BUILT_IN: Final = (
    (
        "rational",
        "spring-damper corrections toward its θ*-optimal path, Boltzmann-rational, tiring",
    ),
    ("oracle", "rational without noise or fatigue, always the best push, minimal delay"),
    ("stochastic", "rational with low rationality (β = 1) and 3x force noise"),
    ("myopic", "corrects only toward the next 0.1 s of its path"),
    ("mistake", "a quarter of its corrections push away from its path"),
    ("lazy", "reacts late to large deviations only, weak and short pushes"),
    ("novice", "slow (0.35 s delay), noisy and late"),
    ("corl2017", "rational fitted to the CoRL 2017 participants (phri calibrate, condition A)"),
)
"""(preset name, `phri list humans` summary); the factory is ``presets.<NAME>_HUMAN``."""

for _name, _summary in _BUILT_IN:
    _factory = f"{_name.upper()}_HUMAN"
    HUMANS.register(_name, f"phri_data.humans.presets:{_factory}", summary=_summary)
del _name, _summary, _factory

_LAZY: Final = {
    "HumanFactory": "base",
    "HumanModel": "base",
    "check_ee_block": "base",
    "in_contact": "base",
    "HandMotion": "hand",
    "HandParams": "hand",
    "HandPredictor": "kalman",
    "HumanParams": "params",
    "sample_participant": "params",
    "PathSampler": "path",
    "PreferredPath": "path",
    "PRESETS": "presets",
    "make_factory": "presets",
    "preset_params": "presets",
    "RationalHuman": "rational",
}

__all__ = [
    "HUMANS",
    "PRESETS",
    "HandMotion",
    "HandParams",
    "HandPredictor",
    "HumanFactory",
    "HumanModel",
    "HumanParams",
    "PathSampler",
    "PreferredPath",
    "RationalHuman",
    "check_ee_block",
    "human_from_params",
    "in_contact",
    "make_factory",
    "preset_params",
    "sample_participant",
]


__getattr__ = lazy_attributes(__name__, _LAZY)
