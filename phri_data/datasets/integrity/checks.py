"""Dataset layout helpers and the cheap integrity check every `phri dataset` command runs first.

`open_checked` is what ``info``, ``sql``, ``merge`` and ``split`` require before they read
anything, at a cost independent of the data volume (no MCAP is opened, no 1 kHz table is read):

* ``dataset.json`` parses (`read_manifest`: format version, paths that stay inside, unique ids);
* every listed file exists inside the dataset with the listed size (one ``stat`` per file);
* ``tables/sessions.parquet`` is listed, readable, has one row per listed session and no other,
  unique session ids, and only finite numbers (NaN / inf are refused, nulls allowed).

Damage these checks cannot see without reading the data (a flipped bit inside an MCAP or a
steps table) is what `phri dataset verify` is for; the commands that copy data (merge, split)
also check every sha256 while copying.
"""

from __future__ import annotations

import os
import re
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Final

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from phri_data.errors import DatasetError
from phri_data.store.dataset_tables import CORRECTIONS_TABLE, PLANS_TABLE, SESSIONS_TABLE
from phri_data.store.manifest import (
    MANIFEST_NAME,
    Manifest,
    dataset_path,
    read_manifest,
)
from phri_data.store.tables import check_session_id, read_parquet

BACKUP_DIR: Final = ".repair-backup"
"""Where `phri dataset repair` keeps every file it replaced (never listed, never read)."""
ROW_TABLES: Final = {
    "sessions": SESSIONS_TABLE,
    "corrections": CORRECTIONS_TABLE,
    "plans": PLANS_TABLE,
}
"""The dataset-wide tables by view name."""
STEPS_DIR: Final = "tables/steps"
REQUIRED_SESSION_COLUMNS: Final = ("session_id", "task")
_SESSION_FILE: Final = re.compile(r"^(?:sessions/(.+)\.mcap|tables/steps/(.+)\.parquet)$")


def mcap_rel(session_id: str) -> str:
    """``sessions/<id>.mcap``."""
    return f"sessions/{check_session_id(session_id)}.mcap"


def steps_rel(session_id: str) -> str:
    """``tables/steps/<id>.parquet``."""
    return f"{STEPS_DIR}/{check_session_id(session_id)}.parquet"


def session_of(rel: str) -> str | None:
    """The session id of a per-session file path (MCAP or steps table), else None."""
    m = _SESSION_FILE.match(rel)
    return None if m is None else (m.group(1) or m.group(2))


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


@dataclass(frozen=True)
class CheckedDataset:
    """A dataset that passed `open_checked`: its manifest and sessions table."""

    root: Path
    manifest: Manifest
    sessions: pa.Table

    def path(self, rel: str) -> Path:
        """Absolute path of a listed file (checked to stay inside the dataset)."""
        return dataset_path(self.root, rel)


def open_checked(root: str | os.PathLike[str]) -> CheckedDataset:
    """Run the cheap checks of the module docstring; DatasetError (one line, naming the file)
    on the first problem, with a hint to run `phri dataset verify`."""
    base = Path(root)
    if not base.is_dir():
        raise DatasetError(f"{base}: not a directory")
    if not (base / MANIFEST_NAME).is_file():
        raise DatasetError(f"{base}: not a phri-data dataset (no {MANIFEST_NAME})")
    manifest = read_manifest(base)
    hint = f"(run `phri dataset verify {base}`)"
    for rel, entry in sorted(manifest.files.items()):
        path = dataset_path(base, rel)
        if not path.is_file():
            raise DatasetError(f"{path}: listed in {MANIFEST_NAME} but missing {hint}")
        size = path.stat().st_size
        if size != entry.bytes:
            raise DatasetError(f"{path}: {size} bytes, {MANIFEST_NAME} says {entry.bytes} {hint}")
    if SESSIONS_TABLE not in manifest.files:
        raise DatasetError(f"{base / MANIFEST_NAME}: does not list {SESSIONS_TABLE}")
    table_path = base / SESSIONS_TABLE
    sessions = read_parquet(table_path)
    check_sessions_table(sessions, manifest, table_path)
    return CheckedDataset(root=base, manifest=manifest, sessions=sessions)


def check_sessions_table(table: pa.Table, manifest: Manifest, where: Path) -> None:
    """Raise DatasetError unless ``table`` has the required columns, one row per manifest
    session and no other, and only finite numbers."""
    missing = [c for c in REQUIRED_SESSION_COLUMNS if c not in table.column_names]
    if missing:
        raise DatasetError(f"{where}: missing columns {missing}")
    counts = Counter(table.column("session_id").to_pylist())
    dupes = sorted(str(i) for i, n in counts.items() if n > 1)
    if dupes:
        raise DatasetError(f"{where}: duplicate session ids {dupes[:5]}")
    listed, seen = set(manifest.sessions), set(counts)
    extra, absent = sorted(seen - listed), sorted(listed - seen)
    if extra:
        raise DatasetError(f"{where}: rows of sessions not in {MANIFEST_NAME}: {extra[:5]}")
    if absent:
        raise DatasetError(f"{where}: no row for listed sessions {absent[:5]}")
    problems = nonfinite_problems(table)
    if problems:
        raise DatasetError(f"{where}: {problems[0]}")
