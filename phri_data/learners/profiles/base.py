"""The `LearnerProfile` protocol and what every profile builds its context from."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from phri_data.learners.base import Array, LearnerContext
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import Task


@dataclass(frozen=True)
class LoggedPlan:
    """A plan the robot logged at session time t_s (s): its waypoints (W, 7) URDF rad over
    their times (W,) s from the plan's start (for the study logs, the coarse TrajOpt plan)."""

    t_s: float
    plan: Trajectory


@dataclass(frozen=True)
class SessionLog:
    """What a replayed session's log says about its robot, for a profile that replays it:
    plans (its logged plans, time order); angle_t_s (A,) s the times it read its joint angles
    (the tracked samples); interaction_t_s (M,) s the times of its interaction samples."""

    plans: tuple[LoggedPlan, ...]
    angle_t_s: Array
    interaction_t_s: Array
    plan_t_s: Array = field(init=False, repr=False)
    """(P,) s the times of `plans`."""

    def __post_init__(self) -> None:
        times = np.array([p.t_s for p in self.plans], dtype=np.float64)
        object.__setattr__(self, "plan_t_s", times)


class LearnerProfile(Protocol):
    """A named way of planning and updating (see `phri_data.learners.profiles`)."""

    name: str
    summary: str
    follows_logs: bool
    """Whether `build` uses a session log (otherwise it ignores one)."""

    def build(
        self, task: Task, kinematics: ArmKinematics, log: SessionLog | None = None
    ) -> LearnerContext:
        """The learner context of `task` under this profile. log: a replayed session's robot
        log; a profile that can replay it makes its plans the plans in force and follows its
        timing (the others ignore it)."""
        ...


def task_context(
    task: Task,
    kinematics: ArmKinematics,
    *,
    plan: Callable[..., Trajectory],
    profile: str,
    theta_min: Array,
    mu_rad_per_nm: float,
    deform: Callable[..., tuple[Array, Trajectory] | None],
    feature_ranges: Mapping[str, float] | None = None,
) -> LearnerContext:
    """A `LearnerContext` of `task` (its features and weights) with a profile's rules."""

    def features(xi: Array) -> Array:
        return np.asarray(task.features(xi, kinematics), dtype=np.float64)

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
        profile=profile,
        theta_min=np.asarray(theta_min, dtype=np.float64),
        mu_rad_per_nm=float(mu_rad_per_nm),
        deform=deform,
        feature_ranges=dict(feature_ranges or {}),
    )
