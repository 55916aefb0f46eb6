"""Constant-acceleration Kalman predictor of the hand position (filterpy; docs/simulation.md).

State x (9,) = [p_x, v_x, a_x, p_y, v_y, a_y, p_z, v_z, a_z] (m, m/s, m/s², world frame). Per
axis F = [[1, dt, dt²/2], [0, 1, dt], [0, 0, 1]], H = [1, 0, 0]; Q = Q_discrete_white_noise(
dim=3, dt, var=process_var) per axis (discrete white-noise model, var in (m/s²)² per step);
R = σ² I₃. Each `step` runs predict then update, so the estimate is the filtered (posterior)
state at the measurement time; horizon[h] = position part of F^(h+1) x, i.e. the predicted
positions (h+1)·dt_s ahead (matrix powers precomputed).

The covariance recursion does not depend on the measurements, so once filterpy's P has
converged (relative change < `STEADY_RTOL`) `process` continues with the steady-state gain
K∞ from filterpy: x_k = (I − K∞H)F x_{k−1} + K∞ z_k — the same filter, ~30× cheaper per sample.
"""

from __future__ import annotations

import math

import numpy as np
from filterpy.common import Q_discrete_white_noise
from filterpy.kalman import KalmanFilter
from numpy.typing import ArrayLike, NDArray

from phri_data.errors import HumanModelError
from phri_data.schema.records import HandBlock

F64 = NDArray[np.float64]
STEADY_RTOL = 1e-12
"""`process` switches to the steady-state gain once P changes by less than this (relative)."""
POS_IDX = np.array([0, 3, 6])
VEL_IDX = np.array([1, 4, 7])
ACC_IDX = np.array([2, 5, 8])
_POS_ROWS = POS_IDX[:, None]
for _a in (POS_IDX, VEL_IDX, ACC_IDX, _POS_ROWS):
    _a.setflags(write=False)
del _a


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    v = float(value)
    if not math.isfinite(v) or v < 0.0 or (v == 0.0 and not allow_zero):
        raise HumanModelError(f"HandPredictor {name}={value!r} must be finite and positive")
    return v


class HandPredictor:
    """Filter a noisy hand-position stream and predict it `horizon_steps` samples ahead.

    dt_s: sample period (s), default 0.01 (100 Hz mocap); measurement_sigma_m: σ of R (m);
    process_var: white-noise variance of Q ((m/s²)² per step; default 0.5, tuned on
    minimum-jerk reaches of 0.2–0.4 m in 0.4–0.8 s with σ = 5 mm); horizon_steps: H >= 1;
    initial_vel_sigma_m_s / initial_acc_sigma_m_s2: prior std of velocity / acceleration at
    `reset` (the prior position std is measurement_sigma_m).
    """

    def __init__(
        self,
        dt_s: float = 0.01,
        measurement_sigma_m: float = 0.005,
        process_var: float = 0.5,
        horizon_steps: int = 10,
        initial_vel_sigma_m_s: float = 0.5,
        initial_acc_sigma_m_s2: float = 5.0,
    ) -> None:
        self.dt_s = _positive("dt_s", dt_s)
        self.measurement_sigma_m = _positive("measurement_sigma_m", measurement_sigma_m)
        self.process_var = _positive("process_var", process_var)
        self.initial_vel_sigma_m_s = _positive("initial_vel_sigma_m_s", initial_vel_sigma_m_s)
        self.initial_acc_sigma_m_s2 = _positive("initial_acc_sigma_m_s2", initial_acc_sigma_m_s2)
        if (
            isinstance(horizon_steps, bool)
            or not isinstance(horizon_steps, int)
            or not (1 <= horizon_steps <= 1000)
        ):
            raise HumanModelError(f"HandPredictor horizon_steps={horizon_steps!r} not in [1, 1000]")
        self.horizon_steps = horizon_steps
        dt = self.dt_s
        f1 = np.array([[1.0, dt, 0.5 * dt * dt], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
        self._F = np.kron(np.eye(3), f1)
        self._H = np.zeros((3, 9))
        self._H[np.arange(3), POS_IDX] = 1.0
        self._Q = Q_discrete_white_noise(dim=3, dt=dt, var=self.process_var, block_size=3)
        self._R = self.measurement_sigma_m**2 * np.eye(3)
        # stacked H F^(h+1), h = 0..H-1: (H*3, 9)
        powers, fk = [], np.eye(9)
        for _ in range(horizon_steps):
            fk = self._F @ fk
            powers.append(self._H @ fk)
        self._horizon_map = np.vstack(powers)
        self._kf: KalmanFilter | None = None
        self._steady: tuple[F64, F64] | None = None
        self.last_t_ns_: int | None = None
        self.velocities_world_m_s_ = np.zeros((0, 3))

    @property
    def horizon_dt_s(self) -> float:
        """Spacing of the horizon samples (s) = dt_s."""
        return self.dt_s

    def reset(self, initial_position_world_m: ArrayLike) -> None:
        """Start at rest at initial_position_world_m (3,) m with the prior stds of __init__."""
        p0 = np.asarray(initial_position_world_m, dtype=np.float64).reshape(-1)
        if p0.shape != (3,) or not np.all(np.isfinite(p0)):
            raise HumanModelError(f"initial_position_world_m must be finite (3,), got {p0!r}")
        kf = KalmanFilter(dim_x=9, dim_z=3)
        kf.F = self._F.copy()
        kf.H = self._H.copy()
        kf.Q = self._Q.copy()
        kf.R = self._R.copy()
        x = np.zeros(9)
        x[POS_IDX] = p0
        kf.x = x.reshape(9, 1)
        prior = np.tile(
            [
                self.measurement_sigma_m**2,
                self.initial_vel_sigma_m_s**2,
                self.initial_acc_sigma_m_s2**2,
            ],
            3,
        )
        kf.P = np.diag(prior)
        self._kf = kf
        self._steady = None
        self.last_t_ns_ = None
        self.velocities_world_m_s_ = np.zeros((0, 3))

    def _filter(self) -> KalmanFilter:
        if self._kf is None:
            raise HumanModelError("HandPredictor: call reset() before step()/process()")
        return self._kf

    @property
    def state(self) -> F64:
        """Current state estimate (9,) [p, v, a per axis] (see module doc)."""
        return np.asarray(self._filter().x, dtype=np.float64).reshape(9).copy()

    @property
    def position_world_m(self) -> F64:
        """Current position estimate (3,) m."""
        out: F64 = self.state[POS_IDX]
        return out

    @property
    def velocity_world_m_s(self) -> F64:
        """Current velocity estimate (3,) m/s (used by learners that predict human motion)."""
        out: F64 = self.state[VEL_IDX]
        return out

    @property
    def acceleration_world_m_s2(self) -> F64:
        """Current acceleration estimate (3,) m/s²."""
        out: F64 = self.state[ACC_IDX]
        return out

    def step(self, z_world_m: ArrayLike) -> tuple[F64, F64, F64]:
        """Predict + update with one measurement z (3,) m.

        Returns (p_est (3,) m, cov_pos (3, 3) m² symmetric, horizon (H, 3) m).
        """
        kf = self._filter()
        z = np.asarray(z_world_m, dtype=np.float64)
        if z.shape != (3,) or not np.isfinite(z).all():
            raise HumanModelError(f"hand measurement must be finite (3,), got {z!r}")
        kf.predict()
        kf.update(z[:, None])
        x = kf.x[:, 0]
        p_cov = kf.P[_POS_ROWS, POS_IDX]
        cov = 0.5 * (p_cov + p_cov.T)  # Joseph-form P is symmetric up to rounding
        horizon = (self._horizon_map @ x).reshape(self.horizon_steps, 3)
        return x[POS_IDX], cov, horizon

    def process(
        self, t_ns: ArrayLike, z_world_m: ArrayLike, p_true_world_m: ArrayLike
    ) -> HandBlock:
        """Filter K measurements z (K, 3) at times t_ns (K,) spaced dt_s; returns a HandBlock.

        p_true_world_m (K, 3) is passed through into the record. The velocity estimates of the
        block are left in ``velocities_world_m_s_`` (K, 3).
        """
        t = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        z = np.asarray(z_world_m, dtype=np.float64)
        p_true = np.asarray(p_true_world_m, dtype=np.float64)
        k = t.shape[0]
        if z.shape != (k, 3) or p_true.shape != (k, 3):
            raise HumanModelError(
                f"process: z {z.shape}, p_true {p_true.shape}; expected ({k}, 3) each"
            )
        dt_ns = self.dt_s * 1e9
        steps = np.diff(t) if self.last_t_ns_ is None else np.diff(t, prepend=self.last_t_ns_)
        if steps.size and np.any(np.abs(steps - dt_ns) > 0.01 * dt_ns):
            raise HumanModelError(f"process: t_ns must be spaced dt_s={self.dt_s} s, got {steps!r}")
        if not np.isfinite(z).all():
            raise HumanModelError("process: measurements contain NaN or inf")
        kf = self._filter()
        xs, ps = np.empty((k, 9)), np.empty((k, 9, 9))
        i = 0
        while i < k and self._steady is None:  # filterpy predict + update until P converges
            p_prev = kf.P.copy()
            kf.predict()
            kf.update(z[i, :, None])
            xs[i] = kf.x[:, 0]
            ps[i] = kf.P
            if np.abs(kf.P - p_prev).max() <= STEADY_RTOL * np.abs(kf.P).max():
                gain = np.array(kf.K)
                self._steady = ((np.eye(9) - gain @ self._H) @ self._F, gain)
            i += 1
        if i < k and self._steady is not None:
            # steady state: P and the gain no longer change, x_k = (I - K H) F x_{k-1} + K z_k
            a, gain = self._steady
            x = np.array(kf.x[:, 0])
            dot = np.dot  # the same BLAS products as ``a @ x + gain @ z[j]``, less dispatch
            for j, z_j in enumerate(z[i:], start=i):
                x = dot(a, x, out=xs[j])  # written in place: row j is x_j
                x += dot(gain, z_j)
            ps[i:] = kf.P
            kf.x = x.copy().reshape(9, 1)
        p_cov = ps[:, _POS_ROWS, POS_IDX]
        covs = 0.5 * (p_cov + p_cov.transpose(0, 2, 1))
        hor = (xs @ self._horizon_map.T).reshape(k, self.horizon_steps, 3)
        est = xs[:, POS_IDX]
        if k:
            self.last_t_ns_ = int(t[-1])
        self.velocities_world_m_s_ = xs[:, VEL_IDX]
        return HandBlock(
            t_ns=t,
            p_hand_true_world_m=p_true,
            p_hand_measured_world_m=z,
            p_hand_predicted_world_m=est,
            cov_hand_world_m2=covs,
            horizon_world_m=hor,
            horizon_dt_s=self.dt_s,
        )
