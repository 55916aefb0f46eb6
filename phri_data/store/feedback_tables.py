"""The feedback tables of a dataset (format 2.1.0): comparisons, demonstrations, e-stops.

``tables/comparisons.parquet``, ``tables/demonstrations.parquet`` and ``tables/estops.parquet``
hold one row per `ComparisonRecord` / `DemonstrationRecord` / `EStopRecord`, with a leading
``session_id`` column; the columns come from the record dataclasses (`arrow_schema`), as for the
corrections and plans tables: scalars as int64 / string, joint paths (W, 7) as
list<fixed_size_list<double>[7]>, EE paths (W, 3) as list<fixed_size_list<double>[3]>, waypoint
times (W,) as list<int64> ns, features Φ (F,) as list<double>, the e-stop state (7,) and (3,)
as fixed_size_list<double>. Rows are in session order, then in the order the session gave its
feedback.

A table is written only when the dataset holds at least one record of its kind, so a dataset
without feedback has exactly the files of format 2.0.0; a missing table reads as empty
(`read_feedback_table`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

import pyarrow as pa

from phri_data.errors import DatasetError
from phri_data.faults import NO_FAULTS, Faults
from phri_data.schema.feedback import (
    ComparisonRecord,
    DemonstrationRecord,
    EStopRecord,
    Feedback,
    feedback_kind,
)
from phri_data.schema.topics import arrow_schema
from phri_data.store.tables import SESSION_ID, read_records, rows_from_records, write_rows_table

COMPARISONS_SCHEMA: Final = arrow_schema(ComparisonRecord, [SESSION_ID])
DEMONSTRATIONS_SCHEMA: Final = arrow_schema(DemonstrationRecord, [SESSION_ID])
ESTOPS_SCHEMA: Final = arrow_schema(EStopRecord, [SESSION_ID])


@dataclass(frozen=True)
class FeedbackTable:
    """One feedback table: its view name, dataset-relative path, record type and schema."""

    name: str
    rel: str
    record: type[Feedback]
    schema: pa.Schema


FEEDBACK_TABLES: Final[Mapping[str, FeedbackTable]] = MappingProxyType(
    {
        "comparison": FeedbackTable(
            "comparisons", "tables/comparisons.parquet", ComparisonRecord, COMPARISONS_SCHEMA
        ),
        "demonstration": FeedbackTable(
            "demonstrations",
            "tables/demonstrations.parquet",
            DemonstrationRecord,
            DEMONSTRATIONS_SCHEMA,
        ),
        "estop": FeedbackTable("estops", "tables/estops.parquet", EStopRecord, ESTOPS_SCHEMA),
    }
)
"""`feedback_kind` -> its table (view names ``comparisons``, ``demonstrations``, ``estops``)."""

FeedbackRows = dict[str, list[dict[str, Any]]]
"""Rows per feedback kind (keys of `FEEDBACK_TABLES`), each a table row as a dict."""


def feedback_rows(session_id: str, feedback: Sequence[Feedback]) -> FeedbackRows:
    """The feedback-table rows of one session, per kind (only kinds it has), in its order.
    The records are checked ones: written by the session's MCAP writer or decoded from it
    (`phri_data.schema.feedback_codec` checks both ways)."""
    out: FeedbackRows = {}
    for rec in feedback:
        out.setdefault(feedback_kind(rec), []).extend(rows_from_records(session_id, [rec]))
    return out


def extend_rows(into: FeedbackRows, more: Mapping[str, Sequence[dict[str, Any]]]) -> None:
    """Append ``more``'s rows to ``into``, per kind."""
    for kind, rows in more.items():
        if rows:
            into.setdefault(kind, []).extend(rows)


def write_feedback_tables(
    dataset_dir: Path, rows: Mapping[str, Sequence[dict[str, Any]]], faults: Faults = NO_FAULTS
) -> list[str]:
    """Write the table of every kind with rows, atomically; their dataset-relative paths.

    ``faults``: the stages of each atomic write (`phri_data.faults`)."""
    unknown = sorted(set(rows) - set(FEEDBACK_TABLES))
    if unknown:
        raise DatasetError(f"{dataset_dir}: unknown feedback kinds {unknown}")
    written = []
    for kind, table in FEEDBACK_TABLES.items():
        if rows.get(kind):
            write_rows_table(dataset_dir / table.rel, rows[kind], table.schema, faults)
            written.append(table.rel)
    return written


def read_feedback_table(
    path: str | os.PathLike[str], kind: str, missing_ok: bool = True
) -> list[tuple[str, Feedback]]:
    """(session_id, record) pairs of a feedback table; ``[]`` for a missing file when
    ``missing_ok`` (a dataset without feedback of that kind, or of format < 2.1.0)."""
    if kind not in FEEDBACK_TABLES:
        raise DatasetError(f"unknown feedback kind {kind!r}; kinds: {', '.join(FEEDBACK_TABLES)}")
    if missing_ok and not Path(path).exists():
        return []
    return read_records(path, FEEDBACK_TABLES[kind].record)


def empty_table(kind: str) -> pa.Table:
    """A feedback table with no rows (what a missing one reads as)."""
    return FEEDBACK_TABLES[kind].schema.empty_table()
