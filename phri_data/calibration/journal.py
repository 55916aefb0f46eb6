"""The calibration journal: every evaluated parameter set and its loss, one JSON line each.

``journal.jsonl`` starts with a line ``{"spec": {...}}`` naming what is being fitted (the real
sessions, the human model, the fitted parameters, the simulated participants, the seed, the
profile and the optimiser settings). Each later line is ``{"u": [...], "loss": L}``: the unit
coordinates of one candidate and its loss. A line is written, flushed and fsynced as soon as
its candidate's sessions are done, so a killed calibration loses at most the candidates in
flight. Resuming runs the same seeded optimiser from the start: every candidate it proposes
again is found here (floats round-trip exactly through JSON) and costs nothing, so the resumed
run continues exactly where the killed one stopped and ends with the same result.

A last line cut off by the kill is dropped (the file is truncated to its last complete line).
A journal whose spec differs from the current request is refused.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Final

from phri_data.errors import ConfigError
from phri_data.store.atomic import atomic_write_bytes

JOURNAL_NAME: Final = "journal.jsonl"

Key = tuple[float, ...]


class Journal:
    """An open journal (see the module docstring); `lookup` / `record` by unit coordinates."""

    def __init__(self, path: Path, spec: dict[str, Any], entries: dict[Key, float]) -> None:
        self.path = path
        self.spec = spec
        self.entries = entries

    @classmethod
    def open(cls, path: Path, spec: dict[str, Any], *, fresh: bool = False) -> Journal:
        """Open (resume) the journal at `path`, or start one (``fresh``: replace it);
        ConfigError if its spec differs."""
        if fresh or not path.exists():
            line = json.dumps({"spec": spec}, sort_keys=True, allow_nan=False) + "\n"
            atomic_write_bytes(path, line.encode())
            return cls(path, spec, {})
        data = path.read_bytes()
        end = data.rfind(b"\n") + 1
        lines = data[:end].decode("utf-8", errors="replace").splitlines()
        try:
            head = json.loads(lines[0]) if lines else None
        except json.JSONDecodeError:
            head = None
        if not isinstance(head, dict) or "spec" not in head:
            raise ConfigError(f"{path}: not a calibration journal (first line has no spec)")
        if head["spec"] != spec:
            changed = sorted(
                k for k in set(spec) | set(head["spec"]) if spec.get(k) != head["spec"].get(k)
            )
            raise ConfigError(
                f"{path}: the journal is of another calibration (differs in {', '.join(changed)});"
                " use --overwrite or another --out"
            )
        entries: dict[Key, float] = {}
        for i, text in enumerate(lines[1:], start=2):
            try:
                row = json.loads(text)
                entries[tuple(float(v) for v in row["u"])] = float(row["loss"])
            except (json.JSONDecodeError, KeyError, TypeError, ValueError):
                raise ConfigError(f"{path}: line {i} is not a journal entry") from None
        if end < len(data):  # a line cut off when the run was killed
            with path.open("r+b") as f:
                f.truncate(end)
                os.fsync(f.fileno())
        return cls(path, spec, entries)

    def lookup(self, u: Sequence[float]) -> float | None:
        """The loss of candidate u, if it was evaluated."""
        return self.entries.get(tuple(float(v) for v in u))

    def record(self, u: Sequence[float], loss: float) -> None:
        """Append candidate u with its loss, durably."""
        key = tuple(float(v) for v in u)
        line = json.dumps({"u": list(key), "loss": float(loss)}, allow_nan=False) + "\n"
        with self.path.open("ab") as f:
            f.write(line.encode())
            f.flush()
            os.fsync(f.fileno())
        self.entries[key] = float(loss)

    def best(self) -> tuple[Key, float] | None:
        """The candidate of lowest loss (the first such, in insertion order), or None."""
        if not self.entries:
            return None
        key = min(self.entries, key=lambda k: self.entries[k])
        return key, self.entries[key]
