"""Build a `LearnerContext` (pure task functions + a planner) from a task and the arm."""

from __future__ import annotations

from phri_data.learners.base import LearnerContext
from phri_data.learners.options.context import sequential_context
from phri_data.learners.profiles import DEFAULT_PROFILE, HOLD_S, PROFILES, SessionLog
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import Task

__all__ = ["HOLD_S", "build_learner_context"]


def build_learner_context(
    task: Task,
    kinematics: ArmKinematics,
    profile: str = DEFAULT_PROFILE,
    log: SessionLog | None = None,
) -> LearnerContext:
    """The context of `task` under the learner profile named `profile` (`PROFILES`: ``dense``,
    ``corl2017``, ``hri2018``; an unknown name is a RegistryError listing the valid ones).
    log: a replayed session's robot log, for a profile that replays it. A sequential task
    plans option sequences whatever the profile (`phri_data.learners.options.context`)."""
    chosen = PROFILES.get(profile)
    if task.kind == "sequential":
        return sequential_context(task, kinematics, profile)
    return chosen.build(task, kinematics, log)
