"""The `LearnerContext` of a sequential task: its plan is the best option sequence under θ.

``plan(θ, q_start, t_start_s)`` returns the joint trajectory (`OptionPlanner.sequence_plan`)
of the option sequence with the highest return under θ (`best_sequence` of the task's
`TabletopModel`), from rest at q_start (None: home) at t_start_s and from the task's initial
state (every object on the table), resting at its end until the task's duration. So the
``none`` learner executes the θ0-optimal sequence (for `tabletop`: stay home) and the session's
"optimal" plan is the θ*-optimal sequence, the one the simulated person wants. ``deform``
makes no update (the option learners do not deform plans); μ is 0.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from phri_data.errors import TaskError
from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.learners.profiles.base import task_context
from phri_data.planning.options import OptionPlanner, TabletopModel, best_sequence
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TabletopTask, Task


def sequential_context(task: Task, kinematics: ArmKinematics, profile: str) -> LearnerContext:
    """The context of a sequential task (module docstring); `profile` is recorded as given."""
    if not isinstance(task, TabletopTask):
        raise TaskError(f"task {task.name!r} is {task.kind} but not a TabletopTask")
    planner = OptionPlanner(task, kinematics)

    @lru_cache(maxsize=8)
    def sequence(theta: tuple[float, ...]) -> tuple[str, ...]:
        return best_sequence(TabletopModel(planner, theta))[0]

    def plan(
        theta: Array, q_start: Array | None, t_start_s: float, warm: Trajectory | None = None
    ) -> Trajectory:
        options = sequence(tuple(float(v) for v in np.asarray(theta, dtype=np.float64)))
        return planner.sequence_plan(options, float(t_start_s), q_start)

    def no_deform(
        current: Trajectory, obs: Observation, mu: float, n: int
    ) -> tuple[Array, Trajectory] | None:
        return None

    return task_context(
        task,
        kinematics,
        plan=plan,
        profile=profile,
        theta_min=np.asarray(task.theta_min, dtype=np.float64),
        mu_rad_per_nm=0.0,
        deform=no_deform,
    )
