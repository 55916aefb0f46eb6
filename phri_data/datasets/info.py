"""`phri dataset info`: what a dataset holds, from ``dataset.json`` and ``sessions.parquet``
(and the feedback tables' footers).

No MCAP, no 1 kHz table and no per-session file is opened or stat'ed, so the cost does not
grow with the recorded data: the checks of `open_intact` (the manifest head, the file table's
columns, the sessions table), then vectorised counts over ``sessions.parquet``, sums over the
file table and the row counts of the feedback tables of format 2.1.0, read from their footers
(``benchmarks/dataset_scale.py``: ~0.5 s at 10^5 sessions on 2 loaded cores, linear in them).
"""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from phri_data.datasets.integrity.checks import FEEDBACK_ROW_TABLES
from phri_data.datasets.reader import open_intact
from phri_data.datasets.sql import aligned_lines
from phri_data.errors import DatasetError
from phri_data.provenance import describe
from phri_data.store.file_table import total_bytes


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
    feedback: Counter[str] = field(default_factory=Counter)
    """Rows per feedback table (``comparisons``, ``demonstrations``, ``estops``; format 2.1.0)
    that the dataset has, from each table's Parquet footer."""


def dataset_info(root: str | os.PathLike[str]) -> DatasetInfo:
    """Read the summary of the dataset at ``root`` (DatasetError if it fails `open_intact`)."""
    ds = open_intact(root)
    table = ds.columns(["task", "learner", "human", "source", "duration_s"])
    files = ds.manifest.files
    keys = [_strings(table, name) for name in ("task", "learner", "human")]
    durations = _column(table, "duration_s")
    grouped = (
        pa.table({"task": keys[0], "learner": keys[1], "human": keys[2], "d": durations})
        .group_by(["task", "learner", "human"])
        .aggregate([("d", "count"), ("d", "sum")])
        .to_pylist()
    )
    groups = sorted(
        (g["task"], g["learner"], g["human"], int(g["d_count"]), float(g["d_sum"])) for g in grouped
    )
    return DatasetInfo(
        path=ds.path,
        name=ds.manifest.name,
        format_version=ds.manifest.format_version,
        created_by=ds.manifest.created_by,
        sessions=ds.checked.num_rows,
        tasks=_counter(keys[0]),
        learners=_counter(keys[1]),
        humans=_counter(keys[2]),
        sources=_counter(_strings(table, "source")),
        duration_s=float(pc.sum(durations).as_py() or 0.0),
        files=len(files),
        bytes=total_bytes(files),
        mcap_bytes=total_bytes(files, ".mcap"),
        table_bytes=total_bytes(files, ".parquet"),
        groups=tuple(groups),
        provenance=ds.manifest.provenance,
        feedback=_feedback_rows(ds.path, files),
    )


def _feedback_rows(root: Path, files: Mapping[str, object]) -> Counter[str]:
    """Rows of each listed feedback table (its footer's count: no row is read)."""
    out: Counter[str] = Counter()
    for name, rel in FEEDBACK_ROW_TABLES.items():
        if rel in files:
            try:
                out[name] = pq.read_metadata(root / rel).num_rows
            except (pa.ArrowException, OSError) as err:
                raise DatasetError(f"{root / rel}: not a readable Parquet file: {err}") from err
    return out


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
        *([("feedback", _counts(info.feedback))] if info.feedback else []),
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


def _strings(table: pa.Table, name: str) -> pa.Array:
    """A column as strings, "?" for null or absent."""
    if name not in table.column_names:
        return pa.array(["?"] * table.num_rows, pa.string())
    column = table.column(name).combine_chunks().cast(pa.string())
    return pc.fill_null(column, "?")


def _column(table: pa.Table, name: str) -> pa.Array:
    """A numeric column as float64, 0 for null or absent."""
    if name not in table.column_names:
        return pa.array([0.0] * table.num_rows, pa.float64())
    return pc.fill_null(table.column(name).combine_chunks().cast(pa.float64()), 0.0)


def _counter(values: pa.Array) -> Counter[str]:
    counts = pc.value_counts(values)
    return Counter(
        dict(
            zip(counts.field("values").to_pylist(), counts.field("counts").to_pylist(), strict=True)
        )
    )


def _counts(counter: Counter[str]) -> str:
    return ", ".join(f"{k} ({n})" for k, n in sorted(counter.items())) or "-"


def _size(n: int) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{n} B"
