"""The human's preferred end-effector trajectory and a fast sampler over it.

Frames: world (robot base, z up), metres, seconds of simulated session time; quaternions xyzw.
"""

from __future__ import annotations

import bisect
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri_data.errors import HumanModelError
from phri_data.robot.rotations import quat_conj, quat_mul, quat_normalize, quat_to_rotvec

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class PreferredPath:
    """The human's preferred EE trajectory, time-stamped (world frame).

    t_s (K,) strictly increasing session times (s); p_world_m (K, 3) EE positions (m);
    quat_world_xyzw (K, 4) EE orientations (normalised on construction). K >= 1; with K == 1 the
    preferred pose is constant. Between samples the pose is interpolated (linear position,
    slerp orientation); before ``t_s[0]`` / after ``t_s[-1]`` it is held at the end pose.

    pose_cost: the person's own objective of a pose, positions (N, 3) and quaternions (N, 4) →
    (N,), lower is better (`phri_data.tasks.features.PoseCost` of θ*); None when the task has
    none. Humans with ``acceptance`` > 0 use it.
    """

    t_s: F64
    p_world_m: F64
    quat_world_xyzw: F64
    pose_cost: Callable[[F64, F64], F64] | None = None

    def __post_init__(self) -> None:
        t = np.array(self.t_s, dtype=np.float64).reshape(-1)
        p = np.array(self.p_world_m, dtype=np.float64)
        q = np.array(self.quat_world_xyzw, dtype=np.float64)
        k = t.shape[0]
        if k < 1:
            raise HumanModelError("PreferredPath.t_s is empty; need at least one sample")
        if p.shape != (k, 3):
            raise HumanModelError(f"PreferredPath.p_world_m has shape {p.shape}, expected ({k}, 3)")
        if q.shape != (k, 4):
            raise HumanModelError(
                f"PreferredPath.quat_world_xyzw has shape {q.shape}, expected ({k}, 4)"
            )
        for name, arr in (("t_s", t), ("p_world_m", p), ("quat_world_xyzw", q)):
            if not np.all(np.isfinite(arr)):
                raise HumanModelError(f"PreferredPath.{name} contains NaN or inf")
        if k > 1 and not np.all(np.diff(t) > 0.0):
            raise HumanModelError("PreferredPath.t_s must be strictly increasing")
        norms = np.linalg.norm(q, axis=1)
        if np.any(norms < 1e-9):
            raise HumanModelError("PreferredPath.quat_world_xyzw contains a zero quaternion")
        q = quat_normalize(q)
        # sign continuity (consecutive quaternions on one hemisphere): flip parity accumulates
        if k > 1:
            step = np.where(np.sum(q[:-1] * q[1:], axis=1) < 0.0, -1.0, 1.0)
            q[1:] *= np.cumprod(step)[:, None]
        for arr in (t, p, q):
            arr.setflags(write=False)
        object.__setattr__(self, "t_s", t)
        object.__setattr__(self, "p_world_m", p)
        object.__setattr__(self, "quat_world_xyzw", q)

    def __len__(self) -> int:
        return int(self.t_s.shape[0])

    @classmethod
    def constant(
        cls, p_world_m: ArrayLike, quat_world_xyzw: ArrayLike, t_s: float = 0.0
    ) -> PreferredPath:
        """A preferred path that holds one pose (p (3,), quat (4,)) forever."""
        return cls(
            np.array([t_s]),
            np.asarray(p_world_m, dtype=np.float64).reshape(1, 3),
            np.asarray(quat_world_xyzw, dtype=np.float64).reshape(1, 4),
        )


class PathSampler:
    """Vectorised pose / velocity look-ups on a `PreferredPath` (per-segment data precomputed).

    Positions are linear and orientations slerped within a segment (slerp written with sinc so
    it is exact and branch-free for nearly equal rotations); velocities are the per-segment
    rates, zero before the first and after the last sample.
    """

    def __init__(self, path: PreferredPath) -> None:
        self.path = path
        t, p, q = path.t_s, path.p_world_m, path.quat_world_xyzw
        if len(path) == 1:  # a constant pose is a one-segment path that does not move
            t, p, q = np.array([t[0], t[0] + 1.0]), np.repeat(p, 2, 0), np.repeat(q, 2, 0)
        self._t, self._p, self._q = t, p, q
        self._k = len(t)
        self._constant = len(path) == 1
        self._t_list = [float(x) for x in t]
        dt = np.diff(t)
        self._inv_dt = 1.0 / dt
        self._dp = np.diff(p, axis=0)
        # per-segment terms of `nearest_time` (start a_m, vector d_m): |d|² (floored), a·d, |a|²
        a, d = p[:-1], self._dp
        self._dd = np.maximum(np.einsum("md,md->m", d, d), 1e-18)
        self._ad = np.einsum("md,md->m", a, d)
        self._aa = np.einsum("md,md->m", a, a)
        self._seg_v = self._dp * self._inv_dt[:, None]
        rel = quat_mul(q[1:], quat_conj(q[:-1]))
        self._seg_w = quat_to_rotvec(rel) * self._inv_dt[:, None]
        if len(path) == 1:
            self._seg_v[:] = 0.0
            self._seg_w[:] = 0.0
        # slerp q(u) = [sin((1-u)θ) q0 + sin(uθ) q1] / sin θ, θ = angle between q0 and q1; θ is
        # clamped to >= 1e-6 so nearly equal rotations need no branch (relative error ~1e-12)
        theta = np.maximum(np.arccos(np.clip(np.sum(q[:-1] * q[1:], axis=1), -1.0, 1.0)), 1e-6)
        # one packed row per segment -> a single fancy-index per look-up
        self._tab = np.column_stack(
            [
                t[:-1],  # 0: segment start time
                self._inv_dt,  # 1
                p[:-1],  # 2:5 start position
                self._dp,  # 5:8 position increment
                q[:-1],  # 8:12 start quaternion
                q[1:],  # 12:16 end quaternion
                theta,  # 16
                1.0 / np.sin(theta),  # 17
                self._seg_v,  # 18:21
                self._seg_w,  # 21:24
            ]
        )

    def lookup(self, t_s: ArrayLike) -> tuple[F64, F64]:
        """Packed segment rows (N, 24) and fractions u (N,) in [0, 1] for times t_s (N,).

        For use with `pose_of` / `velocity_of`, so several quantities share one search.
        """
        t = np.asarray(t_s, dtype=np.float64)
        idx = np.searchsorted(self._t, t, side="right") - 1
        np.maximum(idx, 0, out=idx)
        np.minimum(idx, self._k - 2, out=idx)
        rows = self._tab[idx]
        u = (t - rows[:, 0]) * rows[:, 1]
        np.maximum(u, 0.0, out=u)
        np.minimum(u, 1.0, out=u)
        return rows, u

    @staticmethod
    def pose_of(rows: F64, u: F64) -> tuple[F64, F64]:
        """Positions (N, 3) m and quaternions (N, 4) from `lookup` output."""
        p = rows[:, 2:5] + u[:, None] * rows[:, 5:8]
        th, inv_sin = rows[:, 16], rows[:, 17]
        a = u * th
        w1 = np.sin(a) * inv_sin
        w0 = np.sin(th - a) * inv_sin
        q = w0[:, None] * rows[:, 8:12] + w1[:, None] * rows[:, 12:16]
        return p, q

    def velocity_of(self, t_s: ArrayLike, rows: F64) -> F64:
        """[v (m/s), ω (rad/s)] (N, 6) world velocities from `lookup` rows of times t_s (N,).

        Zero before the first and after the last path sample.
        """
        t = np.asarray(t_s, dtype=np.float64)
        if t.size and t.min() >= self._t[0] and t.max() < self._t[-1]:
            return rows[:, 18:24]
        out: F64 = rows[:, 18:24] * ((t >= self._t[0]) & (t < self._t[-1]))[:, None]
        return out

    def pose(self, t_s: ArrayLike) -> tuple[F64, F64]:
        """Preferred positions (N, 3) m and quaternions (N, 4) xyzw at times t_s (N,)."""
        return self.pose_of(*self.lookup(t_s))

    def velocity(self, t_s: ArrayLike) -> tuple[F64, F64]:
        """Preferred linear (N, 3) m/s and angular (N, 3) rad/s world velocities at t_s (N,)."""
        vw = self.velocity_of(t_s, self.lookup(t_s)[0])
        return vw[:, :3], vw[:, 3:]

    def nearest_time(self, p_world_m: ArrayLike, t_lo_s: float, t_hi_s: float) -> F64:
        """Path times (N,) of the points nearest to p_world_m (N, 3) on the position polyline.

        Only segments overlapping [t_lo_s, t_hi_s] are searched (the human keeps track of where
        along its path it is), so a far part of the path that passes nearby is ignored.
        """
        p = np.asarray(p_world_m, dtype=np.float64)
        n, t = p.shape[0], self._t
        if self._constant:
            return np.full(n, t[0])
        # bisect on the times as floats: np.searchsorted's sides, without its per-call cost
        lo = min(max(bisect.bisect_right(self._t_list, t_lo_s) - 1, 0), self._k - 2)
        hi = min(max(bisect.bisect_left(self._t_list, t_hi_s), lo + 1), self._k - 1)
        # squared distance to segment m: |r|² - 2u (r·d) + u² |d|², r = p - a_m, all as (N, M)
        a, d = self._p[lo:hi], self._dp[lo:hi]  # (M, 3) segment starts / vectors
        dd = self._dd[lo:hi]
        rd = p @ d.T - self._ad[lo:hi]
        u = np.minimum(np.maximum(rd / dd, 0.0), 1.0)
        rr = np.einsum("nd,nd->n", p, p)[:, None] - 2.0 * (p @ a.T) + self._aa[lo:hi]
        best = np.argmin(rr - 2.0 * u * rd + u * u * dd, axis=1)
        seg = lo + best
        out: F64 = t[seg] + u[np.arange(n), best] / self._inv_dt[seg]
        return out
