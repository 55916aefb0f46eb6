"""One place that lists every plug-in family (for `phri list`)."""

from __future__ import annotations

from typing import TYPE_CHECKING, TypeVar

if TYPE_CHECKING:
    from phri_data.registry import Registry

T = TypeVar("T")


def describe_plugins(kind: str) -> list[tuple[str, str]]:
    """(name, one-line summary) of every registered tasks / humans / learners / profiles entry.

    A built-in's summary is the one registered with it, so listing imports no implementation;
    an entry-point plug-in's is the first line of its docstring (which loads that plug-in)."""
    if kind == "tasks":
        from phri_data.tasks import TASKS

        return _summaries(TASKS)
    if kind == "humans":
        from phri_data.humans import HUMANS

        return _summaries(HUMANS)
    if kind == "profiles":
        from phri_data.learners.profiles import PROFILES

        return _summaries(PROFILES)
    from phri_data.learners import LEARNERS

    return _summaries(LEARNERS)


def _summaries(registry: Registry[T]) -> list[tuple[str, str]]:
    return [(name, registry.summary(name)) for name in registry.names()]
