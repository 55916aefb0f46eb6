"""Learner profiles: how a learner's context plans and turns a correction into an update.

A profile builds the `LearnerContext` of a task (`LearnerProfile.build`); it owns the
planner, the deformation rule (which waypoints a correction moves, and when it makes no
update), the weight clip range, the default deformation step μ and, for the one-feature
update, the feature ranges. One registry, `PROFILES`;
`phri_data.learners.context.build_learner_context` picks one by name.

* ``dense`` (`dense`): every waypoint of the task grid free (31 for a 15 s study task),
  replanned from the measured (t, q); the window is the 5 waypoints after t, truncated at the
  goal; clip [θ_min, θ_max] of the task; μ = 0.002 rad/(N·m).
* ``corl2017`` (`study`): the CoRL 2017 robot's 4-waypoint plan from the fixed start,
  upsampled every 0.5 s; window int(t/0.5)+1 .. +5, no update past the plan's end; clip
  [0, θ_max]; μ = 0.01 rad/(N·m).
* ``hri2018`` (`study`): the HRI 2018 robot; as ``corl2017`` with T = 20 s, window
  int((t+0.1)/0.5)+1, clip [−θ_max, θ_max], the study's feature ranges; replaying a session
  log, the logged plans in force and the index the robot last set from its joint readings.

The study profiles' docstrings cite the line of study code behind every setting.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from phri_data.registry import Registry, lazy_attributes

if TYPE_CHECKING:
    from phri_data.learners.profiles.base import LearnerProfile, LoggedPlan, SessionLog
    from phri_data.learners.profiles.dense import HOLD_S, deform_rest_of_plan
    from phri_data.learners.profiles.study import StudyIndexRule, study_index_deformation

__all__ = [
    "DEFAULT_PROFILE",
    "HOLD_S",
    "PROFILES",
    "PROFILE_OF_SOURCE",
    "LearnerProfile",
    "LoggedPlan",
    "SessionLog",
    "StudyIndexRule",
    "default_profile",
    "deform_rest_of_plan",
    "simulation_profile",
    "study_index_deformation",
]

_LAZY: Final = {
    "LearnerProfile": "base",
    "LoggedPlan": "base",
    "SessionLog": "base",
    "HOLD_S": "dense",
    "deform_rest_of_plan": "dense",
    "StudyIndexRule": "study",
    "study_index_deformation": "study",
}
"""Names imported from their module on first use (the planners import scipy and pinocchio:
`phri list profiles` needs none of it)."""

PROFILES: Registry[LearnerProfile] = Registry("learner profile")
PROFILES.register(
    "dense",
    "phri_data.learners.profiles.dense:DENSE_PROFILE",
    summary="every waypoint of the task grid free, replanned from the measured (t, q)",
)
PROFILES.register(
    "corl2017",
    "phri_data.learners.profiles.study:CORL2017_PROFILE",
    summary="CoRL 2017 study robot: 4-waypoint plan from the fixed start, upsampled every "
    "0.5 s; window int(t/0.5)+1; no update past the plan's end; clip [0, max]",
)
PROFILES.register(
    "hri2018",
    "phri_data.learners.profiles.study:HRI2018_PROFILE",
    summary="HRI 2018 study robot: as corl2017 with window int((t+0.1)/0.5)+1, clip "
    "[-max, max], the study's feature ranges; replays the logged plans",
)

DEFAULT_PROFILE: Final = "dense"
"""The profile of simulated sessions of tasks no study defines, and of sessions from an unknown
source."""
PROFILE_OF_SOURCE: Final = {"iact-corl2017": "corl2017", "iact-hri2018": "hri2018"}
"""Default profile of an imported session, by its sessions.parquet ``source`` (importer)."""


def simulation_profile(task: object) -> str:
    """The profile a simulated session of `task` runs under unless one is chosen: its study
    robot's (the task's ``study``: ``corl2017`` for cup, table, laptop and human, ``hri2018``
    for cup-table and hri-table), `DEFAULT_PROFILE` for the other tasks."""
    study = getattr(task, "study", None)
    return study if isinstance(study, str) and study in PROFILES.names() else DEFAULT_PROFILE


def default_profile(source: str | None) -> str:
    """The profile a session from `source` (None / "simulation": simulated) replays under."""
    return PROFILE_OF_SOURCE.get(source or "", DEFAULT_PROFILE)


__getattr__ = lazy_attributes(__name__, _LAZY)
