"""The learner context's replanner: a replan from a measured configuration."""

from __future__ import annotations

import numpy as np

from phri_data.learners.context import build_learner_context
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS


def test_replan_from_a_configuration_pushed_past_a_joint_limit_starts_inside_the_limits() -> None:
    """Closed loop, table/map seed 2: a hard push drove joint 2 to 0.789 rad, below its 0.820 rad
    limit (MuJoCo limits are soft), and the replan refused the start."""
    kin = ArmKinematics()
    task = TASKS.get("table")
    context = build_learner_context(task, kin)
    q = np.asarray(task.start_q_rad, dtype=np.float64).copy()
    q[1] = kin.lower_rad[1] - 0.03
    plan = context.plan(np.asarray(task.theta0, dtype=np.float64), q, 2.0)
    assert plan.t_s[0] == 2.0
    np.testing.assert_allclose(plan.waypoints_rad[0, 1], kin.lower_rad[1])
    np.testing.assert_allclose(np.delete(plan.waypoints_rad[0], 1), np.delete(q, 1))
    assert np.all(plan.waypoints_rad >= kin.lower_rad - 1e-9)
    assert np.all(plan.waypoints_rad <= kin.upper_rad + 1e-9)
