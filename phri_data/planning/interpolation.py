"""Time-parameterisation of joint waypoints for the impedance controller.

A clamped cubic spline (scipy `CubicSpline`, ``bc_type="clamped"``: zero joint velocity at the
first and last waypoint) through waypoints (W, 7) rad at times (W,) s gives the desired joint
angles q_d and velocities qd_d at any time. Before the first time the start is held and after
the last the goal is held, both with zero velocity, so the reference is C¹ (C² inside) over the
whole time line. Between waypoints the spline may overshoot them slightly (it is not monotone);
it is not clipped to the joint limits, which would break C¹.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy.interpolate import CubicSpline

from phri_data.errors import PlanningError
from phri_data.robot.description import N_JOINTS

Array = NDArray[np.float64]


@dataclass(frozen=True)
class WaypointInterpolator:
    """Desired (q, qd) along waypoints_rad (W, 7) reached at times t_s (W,) (seconds)."""

    waypoints_rad: Array
    t_s: Array
    _spline: CubicSpline = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        wp = np.array(self.waypoints_rad, dtype=np.float64)
        ts = np.array(self.t_s, dtype=np.float64)
        if wp.ndim != 2 or wp.shape[1] != N_JOINTS or wp.shape[0] < 2:
            raise PlanningError(f"waypoints_rad must have shape (W >= 2, 7), got {wp.shape}")
        if ts.shape != (wp.shape[0],):
            raise PlanningError(f"t_s must have shape ({wp.shape[0]},), got {ts.shape}")
        if not (np.all(np.isfinite(wp)) and np.all(np.isfinite(ts))):
            raise PlanningError("waypoints_rad and t_s must be finite")
        if not np.all(np.diff(ts) > 0):
            raise PlanningError(f"t_s must be strictly increasing, got {ts.tolist()}")
        wp.setflags(write=False)
        ts.setflags(write=False)
        object.__setattr__(self, "waypoints_rad", wp)
        object.__setattr__(self, "t_s", ts)
        object.__setattr__(self, "_spline", CubicSpline(ts, wp, axis=0, bc_type="clamped"))

    def __call__(self, t_s: float | Array) -> tuple[Array, Array]:
        """q_d (N, 7) rad and qd_d (N, 7) rad/s at times t_s (scalar or (N,)) seconds."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise PlanningError(f"query times must be finite, of shape (N,), got {t.shape}")
        tc = np.clip(t, self.t_s[0], self.t_s[-1])
        q = np.asarray(self._spline(tc), dtype=np.float64)
        qd = np.asarray(self._spline(tc, 1), dtype=np.float64)
        before, after = t <= self.t_s[0], t >= self.t_s[-1]
        q[before], q[after] = self.waypoints_rad[0], self.waypoints_rad[-1]  # held exactly
        qd[before | after] = 0.0
        return q, qd


def interpolate(
    waypoints_rad: Array, t_waypoints_s: Array, t_s: float | Array
) -> tuple[Array, Array]:
    """One-shot `WaypointInterpolator(waypoints_rad, t_waypoints_s)(t_s)`: (q (N, 7), qd (N, 7))."""
    return WaypointInterpolator(waypoints_rad, t_waypoints_s)(t_s)


class SampledReference:
    """`WaypointInterpolator` values on the fixed sample grid t_k = k·dt_s, k = 0 … n−1, for
    consecutive row ranges, evaluated in windows that double from ``first`` to ``largest``
    samples (one spline call per window instead of one per block; `__call__` per point, so
    every value equals a direct evaluation at t_k exactly).

    `rows` (k0, k1) returns q_d (k1−k0, 7) rad and qd_d (k1−k0, 7) rad/s; a range outside the
    current window starts the next window at k0 (a session loop asks for consecutive blocks).
    """

    def __init__(
        self,
        interpolator: WaypointInterpolator,
        dt_s: float,
        n: int,
        first: int = 100,
        largest: int = 1000,
    ) -> None:
        if not (0 < first <= largest):
            raise PlanningError(f"window sizes need 0 < first <= largest, got {first}, {largest}")
        self.interpolator, self.dt_s, self.n = interpolator, float(dt_s), int(n)
        self._next, self._largest = first, largest
        self._lo = self._hi = 0
        self._q = self._qd = np.zeros((0, N_JOINTS))

    def rows(self, k0: int, k1: int) -> tuple[Array, Array]:
        """(q_d, qd_d) at samples k0 … k1−1 (views into the current window)."""
        if not (0 <= k0 < k1 <= self.n) or k1 - k0 > self._largest:
            raise PlanningError(f"rows {k0}:{k1} outside 0:{self.n} or wider than the window")
        if not (self._lo <= k0 and k1 <= self._hi):
            hi = min(self.n, max(k1, k0 + self._next))
            t = np.arange(k0, hi, dtype=np.int64).astype(np.float64) * self.dt_s
            self._q, self._qd = self.interpolator(t)
            self._lo, self._hi = k0, hi
            self._next = min(2 * self._next, self._largest)
        a, b = k0 - self._lo, k1 - self._lo
        return self._q[a:b], self._qd[a:b]
