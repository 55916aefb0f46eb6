"""Parameters of the simulated humans: one frozen dataclass, validated, plus participant sampling.

Every field carries its unit in its name; `HumanParams` is logged whole into the session metadata
(`dataclasses.asdict`), so a session can be re-simulated exactly. Defaults are the `rational`
human; typical pushes are 10–40 N at the EE, which at the arm's 0.4–0.8 m lever arms gives the
shoulder/elbow joint torques of 4–30 N·m around the study's 8 N·m interaction threshold.
"""

# Field names carry SI units (docs/simulation.md: max_force_N, stiffness_N_m), hence mixedCase.

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Final

import numpy as np

from phri_data.errors import HumanModelError

REFERENCE_MODES: Final = ("time", "nearest")
MIN_REACTION_DELAY_S: Final = 0.1
"""One 100 ms physics block: the loop can only pass states that are already simulated."""


@dataclass(frozen=True)
class HumanParams:
    """Every parameter of a simulated human (defaults: the `rational` preset).

    Timing
      reaction_delay_s: 0.2 s — the loop passes EE states this much in the past; in [0.1, 1].
    Trigger (hysteresis)
      pos_threshold_m: 0.05 m — a correction starts when the position error exceeds it ...
      rot_threshold_rad: 0.35 rad (20°) — ... or the orientation error exceeds this;
      release_ratio: 0.4 — it stops when both errors fall below ratio × their thresholds;
      max_push_s: 2.0 s — longest single push; refractory_s: 0.3 s — pause before the next;
      ramp_s: 0.05 s — the force envelope rises 0→1 / falls 1→0 linearly over this time.
    Spring-damper toward the chosen target pose
      stiffness_N_m: 150 N/m; damping_N_s_m: 40 N·s/m; max_force_N: 40 N (norm bound). With
      the 0.2 s reaction delay, stiffer springs (e.g. 400 N/m) oscillate against the robot's
      impedance and turn corrections into sign-alternating pushes;
      rot_stiffness_Nm_rad: 8 N·m/rad; rot_damping_Nm_s_rad: 0.3 N·m·s/rad; max_torque_Nm: 4 N·m;
      integral_gain_1_s: 0 /s — the spring also pulls with k_i × the displacement integrated
      since the correction's onset (a proportional-integral push: harder the longer the robot
      resists); 0 is a pure spring.
    Noise (added before the bound; a first-order low-pass process, stationary std below)
      force_noise_N: 2 N per axis; torque_noise_Nm: 0.2 N·m per axis; noise_corr_s: 0.05 s
      correlation time (0 = white at the physics rate).
    Boltzmann-rational choice of a correction (see `rational.RationalHuman`)
      beta: 20 — inverse temperature over dimensionless candidate scores (0 = uniform);
      max_lookahead_s: 0.6 s and n_lookahead: 4 — candidate targets at
      linspace(0, max_lookahead_s, n_lookahead) ahead along the preferred path;
      n_gain_levels: 3 and gain_spread: 0.5 — gain multipliers linspace(1-spread, 1+spread, n);
      effort_weight: 0.5 — score cost per unit of |F|/max_force_N + |τ|/max_torque_Nm;
      assumed_compliance_m_N: 0.002 m/N and assumed_rot_compliance_rad_Nm: 0.05 rad/(N·m) — the
      human's internal model of how far the robot yields to a push (scores only);
      reference: "nearest" — the deviation is measured against the nearest point of the
      preferred path (searched ±nearest_window_s: 1 s): the person corrects the path's shape,
      which is what the objective features measure; "time" — against the preferred pose at the
      perceived time, so a robot that merely lags is pushed along its path too;
      acceptance: 0 — where the robot's pose is at least as good by the person's own objective
      as the preferred pose it is compared with (θ*ᵀφ of the pose, `PreferredPath.pose_cost`),
      both errors count × (1 − acceptance): 0 wants the preferred path itself, 1 accepts any
      path no worse than it (a robot going round the laptop the other way).
    Mistakes
      mistake_prob: 0 — per correction, probability of pushing toward the mirrored target
      (p - (target - p), likewise for the rotation), i.e. away from the preferred path.
    Fatigue (applied after each correction onset)
      fatigue_rate: 0.03 — gain ← max(fatigue_floor, gain · (1 - fatigue_rate));
      fatigue_floor: 0.3; threshold_growth: 0.03 — thresholds ← thresholds · (1 + growth).
    Population
      participant_spread: 1 — how much the participants drawn from these parameters differ
      (`sample_participant`: × the width of every PARTICIPANT_* range; 0 = all alike). It acts
      only when participants are drawn; a drawn participant keeps the value it was drawn with.
    """

    reaction_delay_s: float = 0.2
    pos_threshold_m: float = 0.05
    rot_threshold_rad: float = 0.35
    release_ratio: float = 0.4
    max_push_s: float = 2.0
    refractory_s: float = 0.3
    ramp_s: float = 0.05
    stiffness_N_m: float = 150.0
    damping_N_s_m: float = 40.0
    max_force_N: float = 40.0
    rot_stiffness_Nm_rad: float = 8.0
    rot_damping_Nm_s_rad: float = 0.3
    max_torque_Nm: float = 4.0
    integral_gain_1_s: float = 0.0
    force_noise_N: float = 2.0
    torque_noise_Nm: float = 0.2
    noise_corr_s: float = 0.05
    beta: float = 20.0
    max_lookahead_s: float = 0.6
    n_lookahead: int = 4
    n_gain_levels: int = 3
    gain_spread: float = 0.5
    effort_weight: float = 0.5
    assumed_compliance_m_N: float = 0.002
    assumed_rot_compliance_rad_Nm: float = 0.05
    reference: str = "nearest"
    nearest_window_s: float = 1.0
    acceptance: float = 0.0
    mistake_prob: float = 0.0
    fatigue_rate: float = 0.03
    fatigue_floor: float = 0.3
    threshold_growth: float = 0.03
    participant_spread: float = 1.0

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            if f.type in ("float", float):
                object.__setattr__(self, f.name, _as_float(f.name, value))
            elif f.type in ("int", int):
                object.__setattr__(self, f.name, _as_int(f.name, value))
            elif not isinstance(value, str):
                raise HumanModelError(f"human parameter {f.name} must be a string, got {value!r}")
        for name, lo, hi, lo_open, hi_open in _RANGES:
            v = float(getattr(self, name))
            bad_lo = v <= lo if lo_open else v < lo
            bad_hi = v >= hi if hi_open else v > hi
            if bad_lo or bad_hi:
                lb, rb = ("(" if lo_open else "["), (")" if hi_open else "]")
                raise HumanModelError(
                    f"human parameter {name}={v!r} is out of range {lb}{lo}, {hi}{rb}"
                )
        if self.reference not in REFERENCE_MODES:
            raise HumanModelError(
                f"human parameter reference={self.reference!r}; valid: {', '.join(REFERENCE_MODES)}"
            )

    def replace(self, **overrides: float | int | str) -> HumanParams:
        """A validated copy with some fields replaced; unknown names raise `HumanModelError`."""
        valid = {f.name for f in dataclasses.fields(self)}
        unknown = sorted(set(overrides) - valid)
        if unknown:
            names = ", ".join(unknown)
            raise HumanModelError(
                f"unknown human parameter(s) {names}; valid: {', '.join(sorted(valid))}"
            )
        return dataclasses.replace(self, **overrides)  # type: ignore[arg-type]

    def to_dict(self) -> dict[str, float | int | str]:
        """Every field as a plain JSON-able dict (python floats / ints / strings)."""
        return dataclasses.asdict(self)


# (field, low, high, low exclusive, high exclusive); every float field must also be finite
_RANGES: Final[tuple[tuple[str, float, float, bool, bool], ...]] = (
    ("reaction_delay_s", MIN_REACTION_DELAY_S, 1.0, False, False),
    ("pos_threshold_m", 0.0, 1.0, True, False),
    ("rot_threshold_rad", 0.0, math.pi, True, False),
    ("release_ratio", 0.0, 1.0, True, True),
    ("max_push_s", 0.0, 60.0, True, False),
    ("refractory_s", 0.0, 60.0, False, False),
    ("ramp_s", 0.0, 1.0, False, False),
    ("stiffness_N_m", 0.0, 1e4, False, False),
    ("damping_N_s_m", 0.0, 1e3, False, False),
    ("max_force_N", 0.0, 500.0, True, False),
    ("rot_stiffness_Nm_rad", 0.0, 1e3, False, False),
    ("rot_damping_Nm_s_rad", 0.0, 1e2, False, False),
    ("max_torque_Nm", 0.0, 100.0, True, False),
    ("integral_gain_1_s", 0.0, 100.0, False, False),
    ("force_noise_N", 0.0, 100.0, False, False),
    ("torque_noise_Nm", 0.0, 10.0, False, False),
    ("noise_corr_s", 0.0, 10.0, False, False),
    ("beta", 0.0, 1e6, False, False),
    ("max_lookahead_s", 0.0, 10.0, False, False),
    ("n_lookahead", 1, 50, False, False),
    ("n_gain_levels", 1, 50, False, False),
    ("gain_spread", 0.0, 1.0, False, True),
    ("effort_weight", 0.0, 100.0, False, False),
    ("assumed_compliance_m_N", 0.0, 1.0, True, False),
    ("assumed_rot_compliance_rad_Nm", 0.0, 10.0, True, False),
    ("nearest_window_s", 0.0, 60.0, True, False),
    ("acceptance", 0.0, 1.0, False, False),
    ("mistake_prob", 0.0, 1.0, False, False),
    ("fatigue_rate", 0.0, 1.0, False, True),
    ("fatigue_floor", 0.0, 1.0, True, False),
    ("threshold_growth", 0.0, 1.0, False, False),
    ("participant_spread", 0.0, 2.0, False, False),
)


def _as_float(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise HumanModelError(f"human parameter {name} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise HumanModelError(f"human parameter {name}={v!r} must be finite")
    return v


def _as_int(name: str, value: object) -> int:
    v = _as_float(name, value)
    if v != int(v):
        raise HumanModelError(f"human parameter {name}={value!r} must be an integer")
    return int(v)


# Per-participant variation used by `sample_participant` (uniform draws):
PARTICIPANT_STIFFNESS_SCALE: Final = (0.7, 1.3)  # × all four stiffness / damping gains
PARTICIPANT_FORCE_SCALE: Final = (0.75, 1.25)  # × max_force_N and max_torque_Nm
PARTICIPANT_DELAY_SHIFT_S: Final = (-0.05, 0.10)  # + reaction_delay_s, clipped to [0.1, 1.0]
PARTICIPANT_THRESHOLD_SCALE: Final = (0.75, 1.5)  # × pos_threshold_m and rot_threshold_rad
PARTICIPANT_NOISE_SCALE: Final = (0.5, 1.5)  # × force_noise_N and torque_noise_Nm
PARTICIPANT_BETA_LOG2_SHIFT: Final = (-1.0, 1.0)  # beta × 2**u
PARTICIPANT_FATIGUE_SCALE: Final = (0.5, 1.5)  # × fatigue_rate and threshold_growth


def sample_participant(base: HumanParams, rng: np.random.Generator) -> HumanParams:
    """One simulated participant: `base` with per-person variation (ranges above, uniform).

    One stiffness factor scales all four gains together (the damping ratio is kept); one force
    factor scales both bounds; one threshold factor both thresholds; one noise factor both noise
    levels. ``base.participant_spread`` = w scales every range about its neutral value (1 for a
    factor, 0 for a shift): a draw u becomes neutral + w (u − neutral), so w = 1 gives the ranges
    above and w = 0 gives `base` itself; the random draws are the same whatever w. Results are
    clipped into the valid ranges, so any valid `base` gives valid params.
    """
    spread = base.participant_spread

    def u(lo_hi: tuple[float, float], neutral: float = 1.0) -> float:
        x = float(rng.uniform(lo_hi[0], lo_hi[1]))
        return x if spread == 1.0 else neutral + spread * (x - neutral)

    k, f, th, nz = (
        u(PARTICIPANT_STIFFNESS_SCALE),
        u(PARTICIPANT_FORCE_SCALE),
        u(PARTICIPANT_THRESHOLD_SCALE),
        u(PARTICIPANT_NOISE_SCALE),
    )
    delay = min(
        max(base.reaction_delay_s + u(PARTICIPANT_DELAY_SHIFT_S, 0.0), MIN_REACTION_DELAY_S), 1.0
    )
    beta = min(base.beta * 2.0 ** u(PARTICIPANT_BETA_LOG2_SHIFT, 0.0), 1e6)
    fat = u(PARTICIPANT_FATIGUE_SCALE)
    return base.replace(
        stiffness_N_m=min(base.stiffness_N_m * k, 1e4),
        damping_N_s_m=min(base.damping_N_s_m * k, 1e3),
        rot_stiffness_Nm_rad=min(base.rot_stiffness_Nm_rad * k, 1e3),
        rot_damping_Nm_s_rad=min(base.rot_damping_Nm_s_rad * k, 1e2),
        max_force_N=min(base.max_force_N * f, 500.0),
        max_torque_Nm=min(base.max_torque_Nm * f, 100.0),
        reaction_delay_s=delay,
        pos_threshold_m=min(base.pos_threshold_m * th, 1.0),
        rot_threshold_rad=min(base.rot_threshold_rad * th, math.pi),
        force_noise_N=min(base.force_noise_N * nz, 100.0),
        torque_noise_Nm=min(base.torque_noise_Nm * nz, 10.0),
        beta=beta,
        fatigue_rate=min(base.fatigue_rate * fat, 0.99),
        threshold_growth=min(base.threshold_growth * fat, 1.0),
    )
