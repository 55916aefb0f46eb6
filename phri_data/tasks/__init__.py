"""Tasks: features Φ with analytic gradients, geometry, start/goal, θ*, θ0 (docs/simulation.md).

``TASKS.get("cup")`` returns a `Task` instance. Registered here, explicitly:
CoRL 2017 study tasks (``kind = "objective"``) ``human`` (0), ``cup`` (1), ``table`` (2),
``laptop`` (3); the HRI 2018 tasks ``hri-table`` (1) and ``cup-table`` (2), both with the
cup and table features;
collaborative RL tasks ``transport`` and ``reach``; the sequential task ``tabletop``.
"""

from __future__ import annotations

from phri_data.tasks.base import Scene, Task, TaskKind
from phri_data.tasks.collaborative import COLLABORATIVE_TASKS, CollaborativeTask, minimum_jerk
from phri_data.tasks.registry import TASKS
from phri_data.tasks.study import STUDY_TASKS, StudyTask, study_config_rad

for _task in (*STUDY_TASKS, *COLLABORATIVE_TASKS):
    TASKS.register(_task.name, _task)
del _task

__all__ = [
    "TASKS",
    "CollaborativeTask",
    "Scene",
    "StudyTask",
    "Task",
    "TaskKind",
    "minimum_jerk",
    "study_config_rad",
]

# Sequential (option) tasks: appended so that parallel edits above stay apart.
from phri_data.tasks.tabletop import SEQUENTIAL_TASKS, TabletopTask  # noqa: E402

for _sequential in SEQUENTIAL_TASKS:
    TASKS.register(_sequential.name, _sequential)
del _sequential
__all__ += ["TabletopTask"]
