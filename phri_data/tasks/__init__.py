"""Tasks: features Φ with analytic gradients, geometry, start/goal, θ*, θ0 (docs/simulation.md).

``TASKS.get("cup")`` returns a `Task` instance. Registered here, explicitly, each by reference
(its module is imported on the first ``TASKS.get`` of one of its tasks; `phri list tasks`
imports none) with the summary `phri list tasks` prints (`task_summary` of the task, checked
by tests/e2e/test_cli_startup.py): CoRL 2017 study tasks (``kind = "objective"``) ``human``
(0), ``cup`` (1), ``table`` (2), ``laptop`` (3); the HRI 2018 tasks ``hri-table`` (1) and
``cup-table`` (2), both with the cup and table features; collaborative RL tasks ``transport``
and ``reach``; the sequential task ``tabletop``.

The classes and helpers below are imported on first use too (``from phri_data.tasks import
StudyTask`` works as before).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from phri_data.registry import lazy_attributes
from phri_data.tasks.registry import TASKS

if TYPE_CHECKING:
    from phri_data.tasks.base import Scene, Task, TaskKind
    from phri_data.tasks.collaborative import CollaborativeTask, minimum_jerk
    from phri_data.tasks.study import StudyTask, study_config_rad
    from phri_data.tasks.tabletop import TabletopTask

_BUILT_IN: Final = (
    ("human", "study:HUMAN", "objective: features efficiency, human; θ* = [1.0, 10.0]"),
    ("cup", "study:CUP", "objective: features efficiency, cup; θ* = [1.0, 1.0]"),
    ("table", "study:TABLE", "objective: features efficiency, table; θ* = [1.0, 1.0]"),
    ("laptop", "study:LAPTOP", "objective: features efficiency, laptop; θ* = [1.0, 10.0]"),
    (
        "hri-table",
        "study:HRI_TABLE",
        "objective: features efficiency, cup, table; θ* = [1.0, 0.0, 1.0]",
    ),
    (
        "cup-table",
        "study:CUP_TABLE",
        "objective: features efficiency, cup, table; θ* = [1.0, 1.0, 1.0]",
    ),
    (
        "transport",
        "collaborative:TRANSPORT",
        "collaborative: features task, human; θ* = [1.0, 0.01]",
    ),
    ("reach", "collaborative:REACH", "collaborative: features task, human; θ* = [1.0, 0.005]"),
    (
        "tabletop",
        "tabletop:TABLETOP",
        "sequential: features path, unplaced, untidy, away; θ* = [1.0, 5.0, 3.0, 5.0]",
    ),
)
"""(name, ``module:attribute`` under ``phri_data.tasks``, `phri list tasks` summary)."""

for _name, _where, _summary in _BUILT_IN:
    TASKS.register(_name, f"phri_data.tasks.{_where}", summary=_summary)
del _name, _where, _summary

_LAZY: Final = {
    "Scene": "base",
    "Task": "base",
    "TaskKind": "base",
    "CollaborativeTask": "collaborative",
    "minimum_jerk": "collaborative",
    "StudyTask": "study",
    "study_config_rad": "study",
    "TabletopTask": "tabletop",
}

__all__ = [
    "TASKS",
    "CollaborativeTask",
    "Scene",
    "StudyTask",
    "TabletopTask",
    "Task",
    "TaskKind",
    "minimum_jerk",
    "study_config_rad",
    "task_summary",
]


def task_summary(task: Task) -> str:
    """The line `phri list tasks` prints for ``task``: kind, feature names, θ*."""
    return f"{task.kind}: features {', '.join(task.feature_names)}; θ* = {list(task.theta_star)}"


__getattr__ = lazy_attributes(__name__, _LAZY)
