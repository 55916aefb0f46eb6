"""The human hand: true motion and its noisy motion-capture measurement (docs/simulation.md).

Model (world frame, metres, seconds; sampled at the motion-capture rate, default 100 Hz = every
10th 1 kHz physics sample, see `HandMotion.decimation`):

- in contact (the human is pushing): the hand is at the grasp point, i.e. the EE position;
- at release (contact → free at the last contact sample t_r): a minimum-jerk segment from the
  grasp point to the rest point = release point + (retract_x_m, retract_y_m, retract_z_m),
  lasting retract_s, then the hand holds still at the rest point;
- before an onset (free → contact at t_c): the free samples in [t_c - approach_s, t_c) follow a
  minimum-jerk approach from the hand's position to the grasp point at t_c. Samples already
  returned by an earlier call cannot change, so the caller passes ``next_onset_s`` (the first
  contact time of the next block, known one block ahead) to start the approach early; without
  it an approach is compressed into the part of the call before the onset, and an onset at a
  call's first sample makes the hand jump to the grasp point;
- before the first contact the hand rests at the initial position given to `reset`.

Minimum jerk: p(t) = p0 + (p1 - p0)(10 u³ - 15 u⁴ + 6 u⁵), u = (t - t0)/T clipped to [0, 1].
Measurement: true position + i.i.d. Gaussian noise, σ = measurement_sigma_m (default 5 mm, a
typical marker-based motion-capture error for a hand cluster) per axis.
"""

from __future__ import annotations

import dataclasses
import itertools
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri_data.errors import HumanModelError

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class HandParams:
    """Hand-motion parameters.

    rate_hz: 100 Hz motion-capture rate; measurement_sigma_m: 0.005 m noise std per axis;
    retract_{x,y,z}_m: (0, 0, 0.15) m rest point offset from the release point (world axes);
    retract_s: 0.6 s retract duration; approach_s: 0.25 s approach duration before an onset.
    """

    rate_hz: float = 100.0
    measurement_sigma_m: float = 0.005
    retract_x_m: float = 0.0
    retract_y_m: float = 0.0
    retract_z_m: float = 0.15
    retract_s: float = 0.6
    approach_s: float = 0.25

    def __post_init__(self) -> None:
        limits = {
            "rate_hz": (0.0, 10_000.0, True),
            "measurement_sigma_m": (0.0, 1.0, False),
            "retract_x_m": (-2.0, 2.0, False),
            "retract_y_m": (-2.0, 2.0, False),
            "retract_z_m": (-2.0, 2.0, False),
            "retract_s": (0.0, 10.0, True),
            "approach_s": (0.0, 10.0, False),
        }
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int | float):
                raise HumanModelError(f"hand parameter {f.name} must be a number, got {v!r}")
            lo, hi, lo_open = limits[f.name]
            v = float(v)
            if not np.isfinite(v) or v > hi or (v <= lo if lo_open else v < lo):
                raise HumanModelError(f"hand parameter {f.name}={v!r} is out of range")
            object.__setattr__(self, f.name, v)

    @property
    def retract_offset_m(self) -> F64:
        """(3,) rest-point offset from the release point, world axes (m)."""
        return np.array([self.retract_x_m, self.retract_y_m, self.retract_z_m])


def min_jerk(t: ArrayLike, t0: float, t1: float, p0: F64, p1: F64) -> F64:
    """Minimum-jerk positions (K, 3) at times t (K,) from p0 (3,) at t0 to p1 (3,) at t1."""
    dur = max(t1 - t0, 1e-12)
    u = np.clip((np.asarray(t, dtype=np.float64) - t0) / dur, 0.0, 1.0)
    shape = u**3 * (10.0 - 15.0 * u + 6.0 * u**2)
    out: F64 = p0 + shape[:, None] * (p1 - p0)
    return out


class HandMotion:
    """True hand positions block by block; state (segment, contact) carries across calls."""

    def __init__(self, params: HandParams | None = None) -> None:
        self.params = params if params is not None else HandParams()
        self._rng: np.random.Generator | None = None
        self._clear(None)

    def _clear(self, initial: F64 | None) -> None:
        self.in_contact_ = False
        self.last_t_: float | None = None
        self.last_pos_: F64 | None = None if initial is None else initial.copy()
        # current free-motion segment (t0, t1, p0, p1); None = hold last_pos_
        self._seg: tuple[float, float, F64, F64] | None = None

    def decimation(self, physics_rate_hz: float = 1000.0) -> int:
        """Physics samples per motion-capture sample (e.g. 1000 / 100 = 10); must be integral."""
        ratio = physics_rate_hz / self.params.rate_hz
        if ratio < 1.0 or abs(ratio - round(ratio)) > 1e-9:
            raise HumanModelError(
                f"hand rate_hz={self.params.rate_hz} does not divide physics rate {physics_rate_hz}"
            )
        return round(ratio)

    def reset(
        self, rng: np.random.Generator, initial_position_world_m: ArrayLike | None = None
    ) -> None:
        """New session; the hand starts resting at initial_position_world_m (3,) m, or (if None)
        at the first EE position + the retract offset."""
        if not isinstance(rng, np.random.Generator):
            raise HumanModelError(f"rng must be a numpy.random.Generator, got {type(rng)}")
        init = None
        if initial_position_world_m is not None:
            init = np.asarray(initial_position_world_m, dtype=np.float64).reshape(3)
            if not np.all(np.isfinite(init)):
                raise HumanModelError("initial_position_world_m contains NaN or inf")
        self._rng = rng
        self._clear(init)

    def positions(
        self,
        t_s: ArrayLike,
        ee_pos_world_m: ArrayLike,
        in_contact: ArrayLike,
        next_onset_s: float | None = None,
    ) -> F64:
        """True hand positions (K, 3) m, world, at times t_s (K,) (mocap rate, increasing).

        ee_pos_world_m (K, 3) m is the grasp point; in_contact (K,) bool (e.g. from
        `phri_data.humans.in_contact` of the decimated human wrench). next_onset_s: time of the
        next contact onset after this call, when the caller knows it — the session loop does,
        one block ahead, because the human's next-block wrench only needs states delayed by
        reaction_delay_s >= 0.1 s. With it the approach starts in this call (toward the current
        grasp point, re-aimed at the onset), so onsets early in a block cause no jump.
        """
        t = np.asarray(t_s, dtype=np.float64).reshape(-1)
        ee = np.asarray(ee_pos_world_m, dtype=np.float64)
        c = np.asarray(in_contact, dtype=bool).reshape(-1)
        k = t.shape[0]
        if ee.shape != (k, 3) or c.shape != (k,):
            raise HumanModelError(
                f"hand inputs: ee_pos {ee.shape}, in_contact {c.shape}; expected ({k}, 3), ({k},)"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(ee))):
            raise HumanModelError("hand inputs contain NaN or inf")
        if (k > 1 and not np.all(np.diff(t) > 0)) or (
            k and self.last_t_ is not None and t[0] <= self.last_t_
        ):
            raise HumanModelError("hand t_s must increase strictly, also across calls")
        out = np.empty((k, 3))
        if k == 0:
            return out
        if self.last_pos_ is None:
            self.last_pos_ = ee[0] + self.params.retract_offset_m
        prev_c, prev_t, prev_p = self.in_contact_, self.last_t_, self.last_pos_
        free_start = 0  # where the latest free run of this call started (0: before the call)
        bounds = [0, *(np.flatnonzero(np.diff(c)) + 1).tolist(), k]
        for i0, i1 in itertools.pairwise(bounds):
            if c[i0]:
                out[i0:i1] = ee[i0:i1]
                if not prev_c:
                    self._approach(out, t, i0, float(t[i0]), ee[i0], free_start)
            else:
                if prev_c:  # release at the previous (contact) sample
                    t_r = prev_t if prev_t is not None else float(t[i0])
                    rest = prev_p + self.params.retract_offset_m
                    self._seg = (t_r, t_r + self.params.retract_s, prev_p, rest)
                free_start = i0
                if self._seg is None:
                    out[i0:i1] = prev_p
                else:
                    out[i0:i1] = min_jerk(t[i0:i1], *self._seg)
            prev_c, prev_t, prev_p = bool(c[i1 - 1]), float(t[i1 - 1]), out[i1 - 1].copy()
        if not prev_c and next_onset_s is not None:
            if not next_onset_s > t[-1]:
                raise HumanModelError(f"next_onset_s={next_onset_s!r} is not after t_s[-1]")
            self._seg = self._approach(out, t, k, float(next_onset_s), ee[-1], free_start)
            prev_p = out[-1].copy()
        self.in_contact_, self.last_t_, self.last_pos_ = prev_c, prev_t, prev_p
        if prev_c:
            self._seg = None
        return out

    def _approach(
        self, out: F64, t: F64, i_end: int, t_c: float, target: F64, free_start: int
    ) -> tuple[float, float, F64, F64] | None:
        """Overwrite free samples [j0, i_end) with t >= t_c - approach_s by a min-jerk reach to
        `target` (3,) arriving at t_c; returns the segment (t0, t1, p0, p1) or None if empty."""
        j0 = max(free_start, int(np.searchsorted(t, t_c - self.params.approach_s, side="left")))
        if j0 >= i_end:
            return self._seg
        if j0 > 0:  # start from the sample before the approach
            t_a, p_a = float(t[j0 - 1]), out[j0 - 1].copy()
        else:  # start from the last sample of the previous call (state not yet updated)
            t_a = self.last_t_ if self.last_t_ is not None else t_c - self.params.approach_s
            p_a = out[0].copy() if self.last_pos_ is None else self.last_pos_.copy()
        seg = (t_a, t_c, p_a, np.array(target, dtype=np.float64))
        out[j0:i_end] = min_jerk(t[j0:i_end], *seg)
        return seg

    def measure(self, p_true_world_m: ArrayLike) -> F64:
        """Mocap measurement (K, 3) m: p_true + N(0, σ²) per axis, σ = measurement_sigma_m."""
        if self._rng is None:
            raise HumanModelError("HandMotion: call reset() before measure()")
        p = np.asarray(p_true_world_m, dtype=np.float64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise HumanModelError(f"p_true_world_m has shape {p.shape}, expected (K, 3)")
        noise = self._rng.standard_normal(p.shape) * self.params.measurement_sigma_m
        out: F64 = p + noise
        return out
