"""``dense``: this package's planner, every waypoint of the task grid free, replanned from
the measured (t, q)."""

from __future__ import annotations

from typing import Final

import numpy as np

from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.learners.profiles.base import SessionLog, task_context
from phri_data.planning.deformation import deform
from phri_data.planning.interpolation import WaypointInterpolator
from phri_data.planning.optimizer import TrajectoryOptimizer
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import Task

HOLD_S = 0.5
"""A dense replan after the last waypoint time holds the goal from t to t + HOLD_S."""
DENSE_MU_RAD_PER_NM: Final = 0.002
"""μ of the dense profile (see `phri_data.learners.map_update`)."""


def deform_rest_of_plan(
    plan: Trajectory, obs: Observation, mu: float, n_deform: int
) -> tuple[Array, Trajectory] | None:
    """Dense rule: ξ_R (W', 7) = the current state (obs.t_s, obs.q_rad) followed by the plan's
    waypoints after obs.t_s; ξ_H moves the n_deform waypoints after the current state by
    μ H u_H (`deform`, truncated at the goal). None when no free waypoint is left."""
    start = plan.next_index(obs.t_s)
    if start >= plan.n_waypoints - 1:
        return None
    times = np.concatenate([[obs.t_s], plan.t_s[start:]])
    xi_r = np.vstack([obs.q_rad, plan.waypoints_rad[start:]])
    xi_h = deform(xi_r, obs.tau_human_Nm, start_index=1, mu=mu, n=n_deform)
    return xi_r, Trajectory(waypoints_rad=xi_h, t_s=times)


class DenseProfile:
    """This package's planner: every waypoint of the task grid free, replanned from (t, q).
    A session log is ignored."""

    name = "dense"
    follows_logs = False
    summary = "every waypoint of the task grid free, replanned from the measured (t, q)"

    def build(
        self, task: Task, kinematics: ArmKinematics, log: SessionLog | None = None
    ) -> LearnerContext:
        optimizer = TrajectoryOptimizer(task, kinematics)
        grid = np.asarray(task.waypoint_times_s(), dtype=np.float64)
        start = np.asarray(task.start_q_rad, dtype=np.float64)
        goal = np.asarray(task.goal_q_rad, dtype=np.float64)
        lower, upper = kinematics.lower_rad, kinematics.upper_rad

        def plan(
            theta: Array, q_start: Array | None, t_start_s: float, warm: Trajectory | None = None
        ) -> Trajectory:
            if q_start is None:
                times, q0 = grid, start
            else:
                later = grid[grid > t_start_s + 1e-6]
                if later.size == 0:
                    return Trajectory(
                        np.vstack([q_start, goal]), np.array([t_start_s, t_start_s + HOLD_S])
                    )
                times = np.concatenate([[t_start_s], later])
                # A hard push can drive a joint past its limit (MuJoCo's soft limits); the new
                # plan starts at the nearest configuration inside the limits.
                q0 = np.clip(np.asarray(q_start, dtype=np.float64), lower, upper)
            if len(times) == 2:
                return Trajectory(np.vstack([q0, goal]), times)
            init = None
            if warm is not None:
                init = WaypointInterpolator(warm.waypoints_rad, warm.t_s)(times)[0]
            theta = np.asarray(theta, dtype=np.float64)
            waypoints = optimizer.plan(theta, q0, goal, len(times), init)
            return Trajectory(np.asarray(waypoints, dtype=np.float64), times)

        return task_context(
            task,
            kinematics,
            plan=plan,
            profile=self.name,
            theta_min=np.asarray(task.theta_min, dtype=np.float64),
            mu_rad_per_nm=DENSE_MU_RAD_PER_NM,
            deform=deform_rest_of_plan,
        )


DENSE_PROFILE: Final = DenseProfile()
"""The registered ``dense`` profile (`phri_data.learners.profiles.PROFILES`)."""
