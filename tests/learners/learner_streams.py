"""Synthetic interaction samples shared by the learner tests (`noisy_stream` is the contract
checks' own, from `phri_data.testing`)."""

from __future__ import annotations

import numpy as np

from phri_data.learners import Observation
from phri_data.learners.base import Learner
from phri_data.robot.kinematics import ArmKinematics
from phri_data.testing import noisy_stream

__all__ = ["noisy_stream", "push"]


def push(
    kin: ArmKinematics, learner: Learner, t_s: float, force_N: tuple[float, ...]
) -> Observation:
    """An interacting sample at the current plan's first waypoint at or after t_s."""
    plan = learner.plan()
    j = min(plan.next_index(t_s - 1e-9), plan.n_waypoints - 2)
    q = plan.waypoints_rad[j]
    wrench = np.concatenate([np.asarray(force_N, dtype=np.float64), np.zeros(3)])
    return Observation(
        t_s=float(plan.t_s[j]) + 0.05,
        q_rad=q,
        qd_rad_s=np.zeros(7),
        tau_human_Nm=kin.jacobian(q).T @ wrench,
        interacting=True,
        ee_pos_world_m=kin.ee_position(q),
        wrench_ee_N=wrench,
    )
