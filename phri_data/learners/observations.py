"""Interaction samples: how logged streams become the 10 Hz `Observation`s learners consume.

Simulated sessions (1 kHz). One definition for the online session loop and for offline replay,
so that a learner replayed on a recorded session sees exactly what it saw online. An
interaction sample covers ``block_steps`` physics samples (100 = 100 ms): its torque is the
block mean τ̄_H of the sensed human torque, *cleaned* as the study robot cleaned it: every
component with |τ̄_H,j| at or below the joint's threshold (`INTERACTION_THRESHOLD_NM`) is set to
0. The sample counts as interaction when any component survives. The learner sees, and effort
sums, the cleaned torque, as in the studies (`clean_torque`). The joint state is the one at the
end of the block (`interaction_sample`, `interaction_samples`).

Imported study logs (~10 Hz, `phri_data.importers`). Their steps rows *are* the logged
samples: tracked joint angles and the study's interaction samples, whose torques the study
already thresholded (it logged only samples in which it detected an interaction, with the
torques below its threshold zeroed). `logged_samples` makes one Observation per row, at the
row's own time, interacting exactly when the row's human torque is nonzero — the study's own
decision, not re-thresholded here (HRI 2018 used 2.5 N·m on joint 4, not 2).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import LearnerError
from phri_data.learners.base import Observation
from phri_data.robot.description import INTERACTION_THRESHOLD_NM
from phri_data.schema.records import StepBlock

Array = NDArray[np.float64]


def clean_torque(tau_human_Nm: Array) -> Array:
    """The study robot's cleaning of a sensed torque (..., 7) N·m: components with |τ_j| at or
    below `INTERACTION_THRESHOLD_NM` become 0 (``pid_trajopt.py``: "zero out torques below
    threshold for cleanliness")."""
    tau = np.asarray(tau_human_Nm, dtype=np.float64)
    out: Array = np.where(np.abs(tau) > INTERACTION_THRESHOLD_NM, tau, 0.0)
    return out


def interaction_sample(
    t_end_s: float,
    q_end_rad: Array,
    qd_end_rad_s: Array,
    ee_pos_end_world_m: Array,
    tau_human_Nm: Array,
    wrench_ee_N: Array,
) -> Observation:
    """One block's Observation: τ_H (N, 7) and wrench (N, 6) over it, the state at its end."""
    tau = clean_torque(_block_mean(tau_human_Nm))
    return Observation(
        t_s=float(t_end_s),
        q_rad=np.asarray(q_end_rad, dtype=np.float64),
        qd_rad_s=np.asarray(qd_end_rad_s, dtype=np.float64),
        tau_human_Nm=tau,
        interacting=bool(np.count_nonzero(tau)),  # any component != 0
        ee_pos_world_m=np.asarray(ee_pos_end_world_m, dtype=np.float64),
        wrench_ee_N=_block_mean(wrench_ee_N),
    )


def _block_mean(rows: Array) -> Array:
    """Column means of rows (N, C): ``rows.mean(axis=0)`` as numpy computes it (the same
    pairwise sum divided by N, bit for bit), without its Python-level wrapper."""
    a = np.asarray(rows, dtype=np.float64)
    out: Array = np.add.reduce(a, axis=0) / a.shape[0]
    return out


def interaction_samples(steps: StepBlock, block_steps: int = 100) -> list[Observation]:
    """Every interaction sample of a session's 1 kHz samples (n, ·), n a multiple of block_steps.

    The end-of-block state of the last block is not in a steps table (it would be sample n);
    its last sample stands in. Learners cannot act on it anyway: the plan has ended.
    """
    n = len(steps)
    if block_steps < 1 or n % block_steps:
        raise LearnerError(f"{n} samples do not split into blocks of {block_steps}")
    dt_s = float(steps.t_ns[1] - steps.t_ns[0]) / 1e9 if n > 1 else 1e-3
    out = []
    for b in range(n // block_steps):
        lo, hi = b * block_steps, (b + 1) * block_steps
        end = min(hi, n - 1)
        out.append(
            interaction_sample(
                float(steps.t_ns[0]) / 1e9 + hi * dt_s,
                steps.q_rad[end],
                steps.qd_rad_s[end],
                steps.ee_pos_world_m[end],
                steps.tau_human_Nm[lo:hi],
                steps.wrench_ee_N[lo:hi],
            )
        )
    return out


def logged_samples(steps: StepBlock) -> list[Observation]:
    """One Observation per row of an imported study session's steps (n rows, irregular ~10 Hz
    times): t_s = the row time, the row's state and torque, interacting = any τ_H,j ≠ 0 (see
    the module docstring). Rows must be in strictly increasing time order."""
    t = np.asarray(steps.t_ns, dtype=np.int64)
    if t.size > 1 and not (np.diff(t) > 0).all():
        raise LearnerError("logged samples must be in strictly increasing time order")
    tau = np.asarray(steps.tau_human_Nm, dtype=np.float64)
    active = np.any(tau != 0.0, axis=1)
    return [
        Observation(
            t_s=float(t[i]) / 1e9,
            q_rad=np.asarray(steps.q_rad[i], dtype=np.float64),
            qd_rad_s=np.asarray(steps.qd_rad_s[i], dtype=np.float64),
            tau_human_Nm=tau[i].copy(),
            interacting=bool(active[i]),
            ee_pos_world_m=np.asarray(steps.ee_pos_world_m[i], dtype=np.float64),
            wrench_ee_N=np.asarray(steps.wrench_ee_N[i], dtype=np.float64),
        )
        for i in range(len(t))
    ]
