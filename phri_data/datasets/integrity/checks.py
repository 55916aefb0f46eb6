"""Dataset layout helpers shared by `open_dataset` and `phri dataset verify` / ``repair``:
session file paths, the sessions-table check and the NaN / inf finders.

Damage the cheap open checks cannot see without reading the data (a flipped bit inside an MCAP
or a steps table) is what `phri dataset verify` is for; the commands that copy data (merge,
split) also check every sha256 while copying.
"""

from __future__ import annotations

from pathlib import Path
from types import MappingProxyType
from typing import Final

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from phri_data.errors import DatasetError
from phri_data.store.dataset_tables import CORRECTIONS_TABLE, PLANS_TABLE, SESSIONS_TABLE
from phri_data.store.feedback_tables import FEEDBACK_TABLES
from phri_data.store.manifest import Manifest
from phri_data.store.paths import MANIFEST_NAME
from phri_data.store.paths import session_of as session_of
from phri_data.store.tables import check_session_id

BACKUP_DIR: Final = ".repair-backup"
"""Where `phri dataset repair` keeps every file it replaced (never listed, never read)."""
ROW_TABLES: Final = {
    "sessions": SESSIONS_TABLE,
    "corrections": CORRECTIONS_TABLE,
    "plans": PLANS_TABLE,
}
"""The dataset-wide tables by view name."""
FEEDBACK_ROW_TABLES: Final = MappingProxyType(
    {table.name: table.rel for table in FEEDBACK_TABLES.values()}
)
"""The feedback tables by view name (format 2.1.0: ``comparisons``, ``demonstrations``,
``estops``); each exists only in a dataset with feedback of its kind, a missing one reads as
empty."""
STEPS_DIR: Final = "tables/steps"
REQUIRED_SESSION_COLUMNS: Final = ("session_id", "task")


def mcap_rel(session_id: str) -> str:
    """``sessions/<id>.mcap``."""
    return f"sessions/{check_session_id(session_id)}.mcap"


def steps_rel(session_id: str) -> str:
    """``tables/steps/<id>.parquet``."""
    return f"{STEPS_DIR}/{check_session_id(session_id)}.parquet"


def nonfinite_rows(column: pa.ChunkedArray | pa.Array) -> np.ndarray:
    """Sorted row indices (int64) of a numeric column, or list column of numbers, holding NaN
    or ±inf anywhere (nulls do not count); empty for non-float columns."""
    arr = column.combine_chunks() if isinstance(column, pa.ChunkedArray) else column
    rows: np.ndarray | None = None
    while pa.types.is_list(arr.type) or pa.types.is_fixed_size_list(arr.type):
        parents = np.asarray(pc.list_parent_indices(arr).to_numpy(), dtype=np.int64)
        rows = parents if rows is None else rows[parents]
        arr = arr.flatten()
    if not pa.types.is_floating(arr.type) or len(arr) == 0:
        return np.zeros(0, np.int64)
    values = np.asarray(arr.fill_null(0.0).to_numpy(zero_copy_only=False), dtype=np.float64)
    bad = np.flatnonzero(~np.isfinite(values))
    return np.unique(bad if rows is None else rows[bad])


def nonfinite_problems(table: pa.Table, label_column: str = "session_id") -> list[str]:
    """One line per column with NaN/inf: column, count, first row and its ``label_column``."""
    out = []
    labels = table.column(label_column) if label_column in table.column_names else None
    for name in table.column_names:
        bad = nonfinite_rows(table.column(name))
        if bad.size:
            first = int(bad[0])
            label = f" (session {labels[first].as_py()!r})" if labels is not None else ""
            out.append(
                f"column {name!r} is NaN or infinite in {bad.size} rows (first: row {first}{label})"
            )
    return out


def check_sessions_table(table: pa.Table, manifest: Manifest, where: Path) -> None:
    """Raise DatasetError unless ``table`` has the required columns, valid and unique session
    ids, no row of a session the manifest does not list, and only finite numbers (a listed
    session without a row is a problem of that session, `Dataset.check_session`). Vectorised:
    ~0.1 s for 10^5 rows."""
    missing = [c for c in REQUIRED_SESSION_COLUMNS if c not in table.column_names]
    if missing:
        raise DatasetError(f"{where}: missing columns {missing}")
    ids = table.column("session_id").combine_chunks()
    listed = manifest.session_ids
    if len(ids) == len(listed) and ids.type == listed.type and ids.equals(listed):
        _check_finite(table, where)  # the writers' case: one row per session, in order
        return
    if not pa.types.is_string(ids.type) or ids.null_count:
        bad = ids.to_pylist()
        i = next((i for i, v in enumerate(bad) if not isinstance(v, str) or not v), 0)
        raise DatasetError(f"{where}: row {i}: field 'session_id' = {bad[i]!r} is invalid")
    empty = pc.equal(pc.utf8_length(ids), 0)
    if pc.any(empty).as_py():
        i = int(pc.index(empty, True).as_py())
        raise DatasetError(f"{where}: row {i}: field 'session_id' = '' is invalid")
    if pc.count_distinct(ids).as_py() != len(ids):
        counts = pc.value_counts(ids).flatten()
        dupes = pc.filter(counts[0], pc.greater(counts[1], 1)).to_pylist()
        raise DatasetError(f"{where}: duplicate session ids {sorted(dupes)[:5]}")
    unlisted = pc.invert(pc.is_in(ids, value_set=listed))
    if pc.any(unlisted).as_py():
        extra = sorted(pc.filter(ids, unlisted).to_pylist())
        raise DatasetError(f"{where}: rows of sessions not in {MANIFEST_NAME}: {extra[:5]}")
    _check_finite(table, where)


def _check_finite(table: pa.Table, where: Path) -> None:
    problems = nonfinite_problems(table)
    if problems:
        raise DatasetError(f"{where}: {problems[0]}")
