"""The dataset-wide tables (sessions, corrections, plans, and the feedback tables of
`phri_data.store.feedback_tables`), rewritten atomically per commit."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from phri_data.faults import NO_FAULTS, Faults
from phri_data.schema.records import CorrectionRecord, PlanRecord
from phri_data.schema.sessions import SESSIONS_SCHEMA
from phri_data.store.feedback_tables import write_feedback_tables
from phri_data.store.tables import (
    CORRECTIONS_SCHEMA,
    PLANS_SCHEMA,
    rows_from_records,
    write_rows_table,
)

SESSIONS_TABLE = "tables/sessions.parquet"
CORRECTIONS_TABLE = "tables/corrections.parquet"
PLANS_TABLE = "tables/plans.parquet"


def correction_rows(
    session_id: str, corrections: Sequence[CorrectionRecord]
) -> list[dict[str, Any]]:
    """corrections.parquet rows of one session."""
    return rows_from_records(session_id, corrections)


def plan_rows(session_id: str, plans: Sequence[PlanRecord]) -> list[dict[str, Any]]:
    """plans.parquet rows of one session."""
    return rows_from_records(session_id, plans)


def write_dataset_tables(
    dataset_dir: Path,
    sessions: Sequence[dict[str, Any]],
    corrections: Sequence[dict[str, Any]],
    plans: Sequence[dict[str, Any]],
    faults: Faults = NO_FAULTS,
    feedback: Mapping[str, Sequence[dict[str, Any]]] | None = None,
) -> list[str]:
    """Write the three tables, then the feedback table of every kind ``feedback`` has rows of
    (`write_feedback_tables`); returns their dataset-relative paths."""
    write_rows_table(dataset_dir / SESSIONS_TABLE, sessions, SESSIONS_SCHEMA, faults)
    write_rows_table(dataset_dir / CORRECTIONS_TABLE, corrections, CORRECTIONS_SCHEMA, faults)
    write_rows_table(dataset_dir / PLANS_TABLE, plans, PLANS_SCHEMA, faults)
    written = write_feedback_tables(dataset_dir, feedback or {}, faults)
    return [SESSIONS_TABLE, CORRECTIONS_TABLE, PLANS_TABLE, *written]
