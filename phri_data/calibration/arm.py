"""The study robot's arm, measured on its own logs: how fast the Jaco followed its plan and how far
a person's push moved it.

The studies' Jaco ran in admittance mode and followed its plan with a joint-velocity PID
(`pid_trajopt.py`). Per joint its measured velocity fits

    q̇ = k_e (q_d − q) + c q̇_d + a τ_H

with q_d(t) the plan in force, τ_H the person's torque (N·m, this package's sign) and a the
admittance (rad/s per N·m). `fit_arm_response` estimates k_e and c (pooled over joints, from the
samples without interaction) and a (per joint, from the interaction samples, with k_e and c
fixed) by least squares. It needs sessions whose plan in force is known at every sample: the
CoRL 2017 condition-A sessions (no learning), whose plan is the logged original one all along.
Velocities are forward differences of the ~10 Hz `tracked/` log; torques are the logged samples
(zero where none was logged within `MATCH_S`). The shipped arm `JACO_ADMITTANCE_*`
(`phri_data.robot.arms`) is this fit.

`replay_arm` checks the fit in physics: it drives the MuJoCo twin along a session's plan with the
logged torques applied at the joints and returns how far it ends up from the logged joint
angles.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import mujoco
import numpy as np
from mujoco import rollout
from numpy.typing import NDArray

from phri_data.errors import ConfigError
from phri_data.importers.base import StudySession
from phri_data.importers.session import STUDY_TORQUE_SIGN
from phri_data.planning.study_planner import upsample
from phri_data.robot.arms import ImpedanceGains
from phri_data.robot.description import STUDY_JOINT_OFFSET_RAD
from phri_data.robot.world import PHYSICS_DT_S, ArmWorld

Array = NDArray[np.float64]

MATCH_S: Final = 0.051
"""A torque sample belongs to the tracked sample within this many seconds (both ~10 Hz)."""
FIT_WINDOW_S: Final = (0.3, 14.8)
"""Samples fitted: after the first reading settles, before the 15 s plan ends."""
MIN_INTERACTION_SAMPLES: Final = 20
"""A joint's admittance is estimated only from at least this many samples above its threshold."""
SAMPLE_HOLD_S: Final = 0.1
"""`replay_arm` holds each logged torque sample for the study's 10 Hz period."""


@dataclass(frozen=True)
class ArmResponse:
    """The fitted arm: k_e (1/s), c, per-joint a (rad/s per N·m; None where a joint has fewer
    than `MIN_INTERACTION_SAMPLES`), R² of the free-motion fit and the sample counts."""

    position_gain_1_s: float
    velocity_feedforward: float
    admittance_rad_s_per_Nm: tuple[float | None, ...]
    free_r2: float
    free_samples: int
    interaction_samples: tuple[int, ...]


@dataclass(frozen=True)
class _Samples:
    lag: Array  # (N, 7) q_d − q, rad
    plan_velocity: Array  # (N, 7) q̇_d, rad/s
    tau: Array  # (N, 7) person's torque, N·m
    velocity: Array  # (N, 7) measured q̇, rad/s


def planned_joint_path(session: StudySession, t_s: Array) -> tuple[Array, Array]:
    """The session's first logged plan, upsampled as the study robot did, at times t_s (N,):
    positions (N, 7) rad and velocities (N, 7) rad/s, study joint convention."""
    if not session.plans:
        raise ConfigError(f"session {session.session_id!r} has no logged plan")
    plan = session.plans[0]
    fine = upsample(plan.waypoints_study_rad, plan.duration_s)
    times = fine.t_s
    q = np.stack([np.interp(t_s, times, fine.waypoints_rad[:, j]) for j in range(7)], axis=1)
    slopes = np.diff(fine.waypoints_rad, axis=0) / np.diff(times)[:, None]
    seg = np.clip(np.searchsorted(times, t_s, side="right") - 1, 0, len(times) - 2)
    qd = np.where((t_s < times[-1])[:, None], slopes[seg], 0.0)
    return q, qd


def _logged_tau(session: StudySession, t_s: Array) -> Array:
    """The person's torque (N, 7) at times t_s: the logged sample within `MATCH_S`, else 0."""
    tau = np.zeros((t_s.size, 7))
    ft = session.force_t_s
    if ft.size == 0:
        return tau
    nearest = np.clip(np.searchsorted(ft, t_s), 1, ft.size - 1)
    before_is_closer = np.abs(ft[nearest - 1] - t_s) <= np.abs(ft[nearest] - t_s)
    pick = np.where(before_is_closer, nearest - 1, nearest)
    close = np.abs(ft[pick] - t_s) < MATCH_S
    tau[close] = STUDY_TORQUE_SIGN * session.force_tau_Nm[pick[close]]
    return tau


def _samples(session: StudySession) -> _Samples:
    t, q = session.tracked_t_s, session.tracked_q_study_rad
    q_d, _ = planned_joint_path(session, t)
    dt = np.diff(t)[:, None]
    keep = (t[:-1] > FIT_WINDOW_S[0]) & (t[:-1] < FIT_WINDOW_S[1]) & (dt[:, 0] > 0)
    return _Samples(
        lag=(q_d - q)[:-1][keep],
        plan_velocity=((q_d[1:] - q_d[:-1]) / dt)[keep],
        tau=_logged_tau(session, t)[:-1][keep],
        velocity=(np.diff(q, axis=0) / dt)[keep],
    )


def fit_arm_response(sessions: Sequence[StudySession]) -> ArmResponse:
    """Least-squares fit of k_e, c and a (module docstring) to `sessions`, each of whose first
    logged plan was in force all along (CoRL 2017 condition A). ConfigError without samples."""
    parts = [_samples(s) for s in sessions]
    if not parts:
        raise ConfigError("fit_arm_response: no sessions to fit")
    lag = np.concatenate([p.lag for p in parts])
    plan_v = np.concatenate([p.plan_velocity for p in parts])
    tau = np.concatenate([p.tau for p in parts])
    vel = np.concatenate([p.velocity for p in parts])
    free = np.all(tau == 0.0, axis=1)
    if not free.any():
        raise ConfigError("fit_arm_response: no sample without interaction")
    design = np.stack([lag[free].ravel(), plan_v[free].ravel()], axis=1)
    target = vel[free].ravel()
    (k_e, c), *_ = np.linalg.lstsq(design, target, rcond=None)
    free_r2 = 1.0 - float(np.var(target - design @ (k_e, c)) / np.var(target))
    residual = vel - k_e * lag - c * plan_v
    admittance: list[float | None] = []
    counts = []
    for j in range(7):
        pushed = tau[:, j] != 0.0
        counts.append(int(pushed.sum()))
        x = tau[pushed, j]
        ok = counts[-1] >= MIN_INTERACTION_SAMPLES
        admittance.append(float(residual[pushed, j] @ x / (x @ x)) if ok else None)
    return ArmResponse(
        position_gain_1_s=float(k_e),
        velocity_feedforward=float(c),
        admittance_rad_s_per_Nm=tuple(admittance),
        free_r2=free_r2,
        free_samples=int(free.sum()),
        interaction_samples=tuple(counts),
    )


def replay_arm(session: StudySession, gains: ImpedanceGains) -> float:
    """RMS joint-angle error (rad, over joints and the tracked samples in `FIT_WINDOW_S`) of the
    MuJoCo twin with `gains` driven along the session's plan from its first logged angles, the
    logged torques applied at the joints (each held `SAMPLE_HOLD_S`)."""
    t_log = session.tracked_t_s
    n = round(FIT_WINDOW_S[1] / PHYSICS_DT_S)
    t = np.arange(n, dtype=np.float64) * PHYSICS_DT_S
    q_d, qd_d = planned_joint_path(session, t)
    tau = np.zeros((n, 7))
    if session.force_t_s.size:
        start = np.round(session.force_t_s / PHYSICS_DT_S).astype(int)
        hold = round(SAMPLE_HOLD_S / PHYSICS_DT_S)
        for k, row in zip(start, STUDY_TORQUE_SIGN * session.force_tau_Nm, strict=True):
            tau[max(k, 0) : max(k + hold, 0)] = row
    world = ArmWorld(gains=gains)
    model, data = world.model, world.data
    offset = np.asarray(STUDY_JOINT_OFFSET_RAD)
    world.reset(session.tracked_q_study_rad[0] + offset)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    control_spec = mujoco.mjtState.mjSTATE_CTRL | mujoco.mjtState.mjSTATE_QFRC_APPLIED
    control = np.zeros((1, n, model.nu + model.nv))
    control[0, :, :7] = q_d + offset
    control[0, :, 7:14] = gains.velocity_control(qd_d)
    control[0][:, model.nu + world.qvel_adr] = tau
    state0 = np.zeros(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state0, spec)
    states = np.zeros((1, n, state0.size))
    rollout.rollout(model, data, state0, control, control_spec=control_spec, state=states)
    q_sim = states[0][:, 1 + world.qpos_adr] - offset
    inside = (t_log > FIT_WINDOW_S[0]) & (t_log < FIT_WINDOW_S[1] - PHYSICS_DT_S)
    rows = np.round(t_log[inside] / PHYSICS_DT_S).astype(int)
    err = q_sim[rows] - session.tracked_q_study_rad[inside]
    return float(np.sqrt(np.mean(err**2)))
