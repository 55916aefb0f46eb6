"""What every session of one task in an import shares (`TaskModel`)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from phri_data.evaluators.replay import memoized_full_plans
from phri_data.learners.base import LearnerContext
from phri_data.learners.context import build_learner_context
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS, Task

Array = NDArray[np.float64]


@dataclass
class TaskModel:
    """Per-task pieces shared by every session of an import: the task, the twin's kinematics,
    a learner context whose full plans are memoized per θ, and Φ(ξ*) of the θ*-optimal plan."""

    task: Task
    kinematics: ArmKinematics
    context: LearnerContext
    phi_optimal: Array

    @classmethod
    def build(cls, task_name: str, kinematics: ArmKinematics) -> TaskModel:
        task = TASKS.get(task_name)
        context = memoized_full_plans(build_learner_context(task, kinematics))
        star = np.asarray(task.theta_star, dtype=np.float64)
        optimal = context.plan(star, None, 0.0)
        return cls(task, kinematics, context, context.features(optimal.waypoints_rad))
