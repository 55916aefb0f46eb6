"""`TASKS`: the one registry of task instances (entry-point group ``phri_data.tasks``).

It is filled explicitly, by reference, when `phri_data.tasks` is imported; third parties add
tasks through the entry-point group (the entry point loads a `Task` instance).
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Final

from phri_data.registry import Registry

if TYPE_CHECKING:
    from phri_data.tasks.base import Task

TASKS: Final[Registry[Task]] = Registry("task", entry_point_group="phri_data.tasks")
