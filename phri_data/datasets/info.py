"""`phri dataset info`: what a dataset holds, from ``dataset.json`` and ``sessions.parquet`` only.

No MCAP and no 1 kHz table is opened, so the cost does not grow with the recorded data (one
``stat`` per listed file, done by `open_intact`, plus reading the sessions table): on the
10,000-session synthetic dataset of ``benchmarks/query.py`` the same checks take ~70 ms.
"""

from __future__ import annotations

import os
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc

from phri_data.datasets.reader import open_intact
from phri_data.datasets.sql import aligned_lines
from phri_data.provenance import describe


@dataclass(frozen=True)
class DatasetInfo:
    """Summary of one dataset. Counters map a name to its number of sessions."""

    path: Path
    name: str
    format_version: str
    created_by: str
    sessions: int
    tasks: Counter[str]
    learners: Counter[str]
    humans: Counter[str]
    sources: Counter[str]
    duration_s: float
    """Total session time (s)."""
    files: int
    bytes: int
    mcap_bytes: int
    table_bytes: int
    groups: tuple[tuple[str, str, str, int, float], ...]
    """(task, learner, human, sessions, total duration s), sorted."""
    provenance: Any = None
    """dataset.json's package versions (`phri_data.provenance`); None: not recorded."""


def dataset_info(root: str | os.PathLike[str]) -> DatasetInfo:
    """Read the summary of the dataset at ``root`` (DatasetError if it fails `open_intact`)."""
    ds = open_intact(root)
    table = ds.table
    files = ds.manifest.files
    mcap = sum(e.bytes for rel, e in files.items() if rel.endswith(".mcap"))
    tables = sum(e.bytes for rel, e in files.items() if rel.endswith(".parquet"))
    durations = _column(table, "duration_s")
    groups = Counter[tuple[str, str, str]]()
    seconds: dict[tuple[str, str, str], float] = {}
    keys = zip(
        _strings(table, "task"), _strings(table, "learner"), _strings(table, "human"), strict=True
    )
    for key, d in zip(keys, durations, strict=True):
        groups[key] += 1
        seconds[key] = seconds.get(key, 0.0) + d
    return DatasetInfo(
        path=ds.path,
        name=ds.manifest.name,
        format_version=ds.manifest.format_version,
        created_by=ds.manifest.created_by,
        sessions=table.num_rows,
        tasks=Counter(_strings(table, "task")),
        learners=Counter(_strings(table, "learner")),
        humans=Counter(_strings(table, "human")),
        sources=Counter(_strings(table, "source")),
        duration_s=float(sum(durations)),
        files=len(files),
        bytes=sum(e.bytes for e in files.values()),
        mcap_bytes=mcap,
        table_bytes=tables,
        groups=tuple((*k, n, float(seconds[k])) for k, n in sorted(groups.items())),
        provenance=ds.manifest.provenance,
    )


def info_lines(info: DatasetInfo) -> list[str]:
    """The summary as an aligned two-column table, then one line per task × learner × human."""
    rows = [
        ("dataset", f"{info.path} ({info.name})"),
        ("format version", f"{info.format_version} (written by {info.created_by})"),
        ("versions", describe(info.provenance)),
        ("sessions", str(info.sessions)),
        ("tasks", _counts(info.tasks)),
        ("learners", _counts(info.learners)),
        ("human models", _counts(info.humans)),
        ("sources", _counts(info.sources)),
        ("duration", f"{info.duration_s:.1f} s ({info.duration_s / 3600:.2f} h)"),
        (
            "size",
            f"{_size(info.bytes)} in {info.files} files "
            f"(MCAP {_size(info.mcap_bytes)}, Parquet {_size(info.table_bytes)})",
        ),
    ]
    width = max(len(k) for k, _ in rows)
    lines = [f"{k.ljust(width)}  {v}" for k, v in rows]
    if info.groups:
        head = ("task", "learner", "human", "sessions", "duration_s")
        body = [(t, lr, h, str(n), f"{d:.1f}") for t, lr, h, n, d in info.groups]
        lines += ["", *aligned_lines([head, *body])]
    return lines


def _strings(table: pa.Table, name: str) -> list[str]:
    if name not in table.column_names:
        return ["?"] * table.num_rows
    return ["?" if v is None else str(v) for v in table.column(name).to_pylist()]


def _column(table: pa.Table, name: str) -> list[float]:
    if name not in table.column_names:
        return [0.0] * table.num_rows
    values = pc.fill_null(table.column(name).cast(pa.float64()), 0.0).to_pylist()
    return [float(v) for v in values]


def _counts(counter: Counter[str]) -> str:
    return ", ".join(f"{k} ({n})" for k, n in sorted(counter.items())) or "-"


def _size(n: int) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} B"
