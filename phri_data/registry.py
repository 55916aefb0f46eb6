"""One generic, explicit registry type; each plug-in family owns exactly one instance.

Example::

    LEARNERS: Registry[LearnerFactory] = Registry("learner", entry_point_group="phri_data.learners")
    LEARNERS.register("map", "phri_data.learners.map_update:MapLearner", summary="online MAP ...")
    LEARNERS.get("map")  # imports phri_data.learners.map_update now, once

An entry is registered either as the plug-in itself or as a reference
``"package.module:attribute"`` to it, with a one-line summary; a reference is imported on the
first `get` of its name, so that listing names and summaries (`phri list`) imports no
implementation. Third-party packages add entries through the entry-point group named at
construction: their names are read on the first lookup, each plug-in is loaded on its own
first `get` (or when its summary, the first line of its docstring, is asked for); a name that
is registered explicitly (a built-in) hides an entry point of the same name.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Generic, TypeVar, cast

from phri_data.errors import RegistryError

if TYPE_CHECKING:
    from importlib.metadata import EntryPoint

T = TypeVar("T")


@dataclass
class _Slot(Generic[T]):
    """One registered name: the loaded plug-in, or how to load it, and its summary."""

    source: str | EntryPoint | None
    """``"module:attribute"`` or an entry point while not loaded yet; None once loaded."""
    value: T | None
    summary: str | None


class Registry(Generic[T]):
    """A name -> plug-in mapping that refuses duplicates and lists valid names on a miss."""

    def __init__(self, kind: str, *, entry_point_group: str | None = None) -> None:
        self.kind = kind
        self._entry_point_group = entry_point_group
        self._slots: dict[str, _Slot[T]] = {}
        self._entry_points_read = entry_point_group is None

    def register(self, name: str, entry: T | str, *, summary: str | None = None) -> None:
        """Add `entry` (the plug-in, or ``"package.module:attribute"`` naming it, imported on
        the first `get`) under `name`, with a one-line `summary` for `phri list` (default: the
        first line of the plug-in's docstring); raises `RegistryError` if the name is taken."""
        if name in self._slots:
            raise RegistryError(f"{self.kind} {name!r} is already registered")
        if isinstance(entry, str):
            if entry.count(":") != 1 or not all(entry.split(":")):
                raise RegistryError(f"{self.kind} {name!r}: {entry!r} is not 'module:attribute'")
            self._slots[name] = _Slot(entry, None, summary)
        else:
            self._slots[name] = _Slot(None, entry, summary)

    def decorator(self, name: str, *, summary: str | None = None) -> Callable[[T], T]:
        """``@REGISTRY.decorator("name")`` form of `register`."""

        def wrap(entry: T) -> T:
            self.register(name, entry, summary=summary)
            return entry

        return wrap

    def get(self, name: str) -> T:
        """The entry registered as `name` (imported now if registered by reference); the error
        lists every valid name."""
        self._read_entry_points()
        try:
            slot = self._slots[name]
        except KeyError:
            valid = ", ".join(sorted(self._slots)) or "(none)"
            raise RegistryError(f"unknown {self.kind} {name!r}; valid: {valid}") from None
        if slot.source is not None:  # a reference: import it once
            slot.value = cast(T, _load(slot.source))
            slot.source = None
        return cast(T, slot.value)

    def summary(self, name: str) -> str:
        """The one-line summary of `name`: the registered one, else the first line of the
        plug-in's docstring (which loads it)."""
        self._read_entry_points()
        slot = self._slots.get(name)
        if slot is not None and slot.summary is not None:
            return slot.summary
        doc = getattr(self.get(name), "__doc__", None) or ""
        return doc.strip().split("\n", 1)[0]

    def names(self) -> list[str]:
        """Registered names (explicit and entry points), sorted; loads nothing."""
        self._read_entry_points()
        return sorted(self._slots)

    def __contains__(self, name: object) -> bool:
        self._read_entry_points()
        return name in self._slots

    def __iter__(self) -> Iterator[str]:
        return iter(self.names())

    def __len__(self) -> int:
        return len(self.names())

    def _read_entry_points(self) -> None:
        if self._entry_points_read or self._entry_point_group is None:
            return
        self._entry_points_read = True
        from importlib.metadata import entry_points  # ~20 ms: only when names are needed

        for ep in entry_points(group=self._entry_point_group):
            if ep.name not in self._slots:
                self._slots[ep.name] = _Slot(ep, None, None)


def _load(source: str | EntryPoint) -> object:
    """Import what ``"module:attribute"`` (or an entry point) names."""
    if not isinstance(source, str):
        return source.load()
    module, attribute = source.split(":")
    return getattr(importlib.import_module(module), attribute)


def lazy_attributes(package: str, modules: Mapping[str, str]) -> Callable[[str], object]:
    """A module ``__getattr__`` for `package` that imports each name of `modules` (name ->
    submodule of `package`) on first use, so that importing the package (its registry, for
    `phri list`) imports none of them: ``__getattr__ = lazy_attributes(__name__, {...})``."""

    def lazy_getattr(name: str) -> object:
        if name in modules:
            return getattr(importlib.import_module(f"{package}.{modules[name]}"), name)
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return lazy_getattr
