"""The `HumanModel` protocol, its registry, and helpers shared by every simulated human.

How the session loop calls a model (docs/simulation.md): physics runs at 1 kHz in blocks of
100 ms. For the block [t0, t0 + 0.1 s) the loop passes, for each of the N physics sample times t,
the EE state at ``t - params.reaction_delay_s`` (already simulated, hence the delay is >= 0.1 s).
The model returns the wrench it applies at the EE (link 7 origin) at those N times, world axes:
``[Fx, Fy, Fz (N), τx, τy, τz (N·m)]``. Consecutive calls are consecutive blocks; the model keeps
its own state (contact / hysteresis, fatigue, current correction) between them, and `reset`
clears it completely (same rng seed ⇒ identical output).

A model returns *exactly zero* rows while it is not touching the robot, so `in_contact` recovers
the contact mask needed by the hand model from the wrench alone.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from phri_data.errors import HumanModelError
from phri_data.humans.params import HumanParams
from phri_data.humans.path import PreferredPath

F64 = NDArray[np.float64]
ParamValue = float | int | str


@runtime_checkable
class HumanModel(Protocol):
    """A simulated human that pushes the robot's end effector."""

    name: str
    params: HumanParams

    def reset(self, preferred: PreferredPath, rng: np.random.Generator) -> None:
        """Start a new session with the preferred EE path; clears all internal state."""
        ...

    def wrench(
        self,
        t_s: ArrayLike,
        ee_pos_world_m: ArrayLike,
        ee_quat_world_xyzw: ArrayLike,
        ee_vel_world_m_s: ArrayLike,
        ee_angvel_world_rad_s: ArrayLike,
    ) -> F64:
        """Wrench (N, 6) [N, N·m] at sample times t_s (N,) given the *delayed* EE states.

        ee_pos_world_m (N, 3) m; ee_quat_world_xyzw (N, 4); ee_vel_world_m_s (N, 3) m/s;
        ee_angvel_world_rad_s (N, 3) rad/s — all world frame, observed at ``t_s - delay``.
        """
        ...

    def params_dict(self) -> dict[str, ParamValue]:
        """Every parameter plus ``"model"`` (the registry name), JSON-able."""
        ...


HumanFactory = Callable[..., HumanModel]
"""``factory(**overrides) -> HumanModel``; overrides are `HumanParams` field names."""


def in_contact(wrench: ArrayLike) -> NDArray[np.bool_]:
    """Contact mask (N,) of a wrench block (N, 6): True where any component is non-zero."""
    w = np.asarray(wrench)
    if w.ndim != 2 or w.shape[1] != 6:
        raise HumanModelError(f"wrench has shape {w.shape}, expected (N, 6)")
    out: NDArray[np.bool_] = np.any(w != 0.0, axis=1)
    return out


def check_ee_block(
    t: ArrayLike, p: ArrayLike, q: ArrayLike, v: ArrayLike, w: ArrayLike
) -> tuple[F64, F64, F64, F64, F64]:
    """Cast one block of EE states to float64 and check shapes, finiteness and time order.

    Returns (t (N,), pos (N, 3), quat (N, 4), vel (N, 3), angvel (N, 3)); raises
    `HumanModelError` naming the bad input. Shared by `HumanModel` implementations.
    """
    t = np.asarray(t, dtype=np.float64)
    if t.ndim != 1:
        raise HumanModelError(f"t_s has shape {t.shape}, expected (N,)")
    n = t.shape[0]
    arrays = [np.asarray(a, dtype=np.float64) for a in (p, q, v, w)]
    for name, a, k in zip(_STATE_NAMES, arrays, (3, 4, 3, 3), strict=True):
        if a.shape != (n, k):
            raise HumanModelError(f"{name} has shape {a.shape}, expected ({n}, {k})")
    if not np.isfinite(np.concatenate([t[:, None], *arrays], axis=1)).all():
        for name, a in zip(("t_s", *_STATE_NAMES), [t, *arrays], strict=True):
            if not np.all(np.isfinite(a)):
                raise HumanModelError(f"{name} contains NaN or inf")
    if n > 1 and not (t[1:] > t[:-1]).all():
        raise HumanModelError("t_s must be strictly increasing")
    return t, arrays[0], arrays[1], arrays[2], arrays[3]


_STATE_NAMES = ("ee_pos_world_m", "ee_quat_world_xyzw", "ee_vel_world_m_s", "ee_angvel_world_rad_s")
