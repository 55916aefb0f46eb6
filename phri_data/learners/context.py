"""Build a `LearnerContext` (pure task functions + a planner) from a task and the arm."""

from __future__ import annotations

import numpy as np

from phri_data.learners.base import Array, LearnerContext
from phri_data.planning.interpolation import WaypointInterpolator
from phri_data.planning.optimizer import TrajectoryOptimizer
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import Task

HOLD_S = 0.5
"""A replan after the last waypoint time holds the goal from t to t + HOLD_S."""


def build_learner_context(task: Task, kinematics: ArmKinematics) -> LearnerContext:
    """Features and a warm-started replanner over the task's waypoint grid."""
    optimizer = TrajectoryOptimizer(task, kinematics)
    grid = np.asarray(task.waypoint_times_s(), dtype=np.float64)
    start = np.asarray(task.start_q_rad, dtype=np.float64)
    goal = np.asarray(task.goal_q_rad, dtype=np.float64)
    lower, upper = kinematics.lower_rad, kinematics.upper_rad

    def features(xi: Array) -> Array:
        return np.asarray(task.features(xi, kinematics), dtype=np.float64)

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
            # A hard push can drive a joint past its limit (MuJoCo's soft limits); the new plan
            # starts at the nearest configuration inside the limits.
            q0 = np.clip(np.asarray(q_start, dtype=np.float64), lower, upper)
        if len(times) == 2:
            return Trajectory(np.vstack([q0, goal]), times)
        init = None
        if warm is not None:
            init = WaypointInterpolator(warm.waypoints_rad, warm.t_s)(times)[0]
        waypoints = optimizer.plan(np.asarray(theta, dtype=np.float64), q0, goal, len(times), init)
        return Trajectory(np.asarray(waypoints, dtype=np.float64), times)

    return LearnerContext(
        task_name=task.name,
        task_kind=task.kind,
        feature_names=tuple(task.feature_names),
        theta0=np.asarray(task.theta0, dtype=np.float64),
        theta_star=np.asarray(task.theta_star, dtype=np.float64),
        theta_max=np.asarray(task.theta_max, dtype=np.float64),
        update_gain=np.asarray(task.update_gain, dtype=np.float64),
        duration_s=float(task.duration_s),
        features=features,
        plan=plan,
    )
