"""Provenance of a dataset's numbers: the versions of the packages that computed them.

``dataset.json`` (format 1.1 on) and ``evaluation.json`` hold a field ``provenance``::

    {"python": "3.11.7",
     "packages": {"filterpy": "2.0.0", "mujoco": "4.1.0", "numpy": "2.4.6",
                  "phri-data": "0.1.0", "pin": "4.1.0", "scipy": "1.17.1"}}

`PACKAGES` are the ones that decide the numbers: physics (mujoco), kinematics and Jacobians
(pin, i.e. pinocchio), numerics and the trajectory optimiser (numpy, scipy), the hand's Kalman
filter (filterpy) and this package. Versions are the installed distributions' as
`importlib.metadata` reports them (null for one that is not installed); ``python`` is
`platform.python_version`. Nothing else enters (no time, no host name), so the same seed,
config and installed versions still give byte-identical files.

Who writes what:

* ``record``, ``import``, ``evaluate``: the running install's (`current_provenance`).
* ``repair``: keeps the manifest's, since it regenerates tables exactly from the MCAPs (the
  source of truth, computed by the recorded versions); a manifest without the field (format
  1.0) stays without. Only when no readable ``dataset.json`` is left does it write the running
  install's (every table it lists was then computed by repair).
* ``split``: the source's.
* ``merge``: the inputs' when they all agree; otherwise the list of their distinct entries in
  input order (``null`` for an input that records none), and `version_difference` gives the
  one-line warning the command prints.
"""

from __future__ import annotations

import platform
from collections.abc import Sequence
from importlib import metadata
from typing import Any, Final

PACKAGES: Final = ("filterpy", "mujoco", "numpy", "phri-data", "pin", "scipy")
"""Distributions whose versions are recorded (sorted)."""
FIELD: Final = "provenance"
"""The key in ``dataset.json`` and ``evaluation.json``."""


def current_provenance() -> dict[str, Any]:
    """The running install's entry (module docstring)."""
    return {
        "python": platform.python_version(),
        "packages": {name: _version(name) for name in PACKAGES},
    }


def _version(name: str) -> str | None:
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def provenance_problem(value: Any) -> str | None:
    """Why ``value`` is not a valid ``provenance`` field (None when it is): an entry, or a
    non-empty list of entries and nulls (merged inputs)."""
    if isinstance(value, list):
        if not value:
            return "is an empty list"
        for i, entry in enumerate(value):
            why = None if entry is None else _entry_problem(entry)
            if why:
                return f"[{i}] {why}"
        return None
    return _entry_problem(value)


def _entry_problem(entry: Any) -> str | None:
    if not isinstance(entry, dict):
        return f"must be an object, got {entry!r:.60}"
    if not isinstance(entry.get("python"), str):
        return f"python = {entry.get('python')!r:.40} is not a version string"
    packages = entry.get("packages")
    if not isinstance(packages, dict):
        return f"packages = {packages!r:.60} is not an object"
    for name, version in packages.items():
        if not isinstance(name, str) or not (version is None or isinstance(version, str)):
            return f"packages[{name!r:.40}] = {version!r:.40} is not a version string or null"
    return None


def entries(value: Any) -> list[dict[str, Any] | None]:
    """The entries of a ``provenance`` field (None: a dataset that records none)."""
    if isinstance(value, list):
        return list(value)
    return [value]


def combine(values: Sequence[Any]) -> Any:
    """The ``provenance`` of a merge of datasets with these fields (None: none recorded)."""
    distinct: list[dict[str, Any] | None] = []
    for value in values:
        for entry in entries(value):
            if entry not in distinct:
                distinct.append(entry)
    return distinct[0] if len(distinct) == 1 else distinct


def version_difference(values: Sequence[Any], names: Sequence[str]) -> str | None:
    """One line naming what differs between the inputs ``names`` with ``provenance`` fields
    ``values`` (None when they all record the same versions)."""
    if len({repr(entries(v)) for v in values}) <= 1 and None not in entries(values[0]):
        return None
    unknown = [n for n, v in zip(names, values, strict=True) if None in entries(v)]
    keys = ["python", *sorted({k for v in values for e in entries(v) if e for k in e["packages"]})]
    diffs = []
    for key in keys:
        seen = [(n, _versions(v, key)) for n, v in zip(names, values, strict=True)]
        if len({vs for n, vs in seen if n not in unknown}) > 1:
            diffs.append(f"{key} " + ", ".join(f"{vs} ({n})" for n, vs in seen if n not in unknown))
    if unknown:
        diffs.append(f"no versions recorded in {', '.join(unknown)}")
    known_differ = len(diffs) > bool(unknown)
    head = (
        "inputs made with different package versions"
        if known_differ
        else "inputs' package versions unknown"
    )
    return f"{head}: " + "; ".join(diffs)


def _versions(value: Any, key: str) -> str:
    found = []
    for entry in entries(value):
        if entry is not None:
            v = entry["python"] if key == "python" else entry["packages"].get(key)
            if str(v) not in found:
                found.append(str(v))
    return "/".join(found)


def describe(value: Any) -> str:
    """One line for `phri dataset info`."""
    if value is None:
        return "not recorded (written before format 1.1)"
    lines = [_describe_entry(e) for e in entries(value)]
    return lines[0] if len(lines) == 1 else "mixed: " + " | ".join(lines)


def _describe_entry(entry: dict[str, Any] | None) -> str:
    if entry is None:
        return "not recorded"
    packages = ", ".join(f"{k} {v}" for k, v in sorted(entry["packages"].items()))
    return f"python {entry['python']}, {packages}"
