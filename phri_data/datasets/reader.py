"""Open a dataset directory for reading (docs/format.md): the one way every command opens one.

``open_dataset(path)`` runs the checks every command needs, at a cost independent of the data
volume and of the number of files (no MCAP is opened, no 1 kHz table is read, no per-session
file is touched: ~0.3 s for 10^5 sessions, docs/scale.md), and fails with a `DatasetError`
naming the file, field and bad value:

* ``dataset.json`` exists (else "not a phri-data dataset") and passes `read_manifest` (a newer
  major ``format_version`` is refused, naming both versions; the file table matches its
  checksum; paths stay inside; unique ids);
* every listed dataset-wide file (the sessions, corrections and plans tables, and the feedback
  tables of format 2.1.0 where the dataset has feedback) exists with the listed size;
* ``tables/sessions.parquet`` is listed, readable, has the columns
  `REQUIRED_SESSION_COLUMNS`, unique
  session ids, no row of a session the manifest does not list, and only finite numbers
  (vectorised).

A problem of one session's own files (its MCAP or steps table missing or of the wrong size, or
no row for it) is not raised by `open_dataset`, so that a caller can skip a bad session, and
it is looked for only when that session is used (one ``stat``, `Dataset.file_problem`):
`Dataset.check_session` (can the session be evaluated?) raises those of its row and steps table,
and also reads its 1 kHz samples for NaN/inf (the message names the file, the column and the
first bad row). Commands that need a row for every session (info, sql, merge, split) call
`Dataset.require_intact`; merge and split check each file's size and sha256 as they copy it.
What only `phri dataset verify` pays for (every file, every sha256, every MCAP's structure) is
in `phri_data.datasets.integrity`.
`Dataset.config` parses the stored `SessionConfig` (``config_json``), needed to re-simulate a
session.

Reading never modifies the dataset: files are opened read-only, nothing is written.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path
from types import MappingProxyType
from typing import Any, Final

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from phri_data.datasets.integrity.checks import (
    FEEDBACK_ROW_TABLES,
    REQUIRED_SESSION_COLUMNS,
    ROW_TABLES,
    check_sessions_table,
)
from phri_data.errors import ConfigError, DatasetError, PhriDataError
from phri_data.recorders.config import SessionConfig, session_config_from_dict
from phri_data.schema.feedback import Feedback, feedback_order
from phri_data.schema.records import StepBlock
from phri_data.store.dataset_tables import SESSIONS_TABLE
from phri_data.store.feedback_tables import FEEDBACK_TABLES, empty_table, read_feedback_table
from phri_data.store.manifest import Manifest, read_manifest
from phri_data.store.paths import MANIFEST_NAME, dataset_path
from phri_data.store.tables import (
    STEPS_SCHEMA,
    check_session_id,
    read_parquet,
    read_steps_table,
    steps_table_path,
)

DATASET_TABLES: Final = (*ROW_TABLES.values(), *FEEDBACK_ROW_TABLES.values())
"""The dataset-wide files `open_dataset` stats when listed (a few, whatever the number of
sessions; the feedback tables exist only in a dataset with feedback)."""
FINITE_COLUMNS: Final = tuple(f.name for f in STEPS_SCHEMA if f.name not in ("session_id",))
"""Steps columns that must hold only finite numbers (forces, torques, states, times)."""


@dataclass(frozen=True)
class SessionEntry:
    """One session of a dataset: its id, its sessions.parquet row (None: no row) and the path
    of its steps table (which may not exist; see `Dataset.check_session`)."""

    session_id: str
    row: dict[str, Any] | None
    steps_path: Path

    @property
    def task(self) -> str:
        """Task name of the session ('' when it has no row)."""
        return "" if self.row is None else str(self.row.get("task") or "")


@dataclass(frozen=True)
class Dataset:
    """An opened dataset: root path, manifest and the checked columns of the sessions table
    (the full `table` and its sessions, in manifest order, `sessions`, are read on first use)."""

    path: Path
    manifest: Manifest
    checked: pa.Table
    """The columns of ``sessions.parquet`` `open_dataset` checked: session_id, task and every
    numeric one (what `info` needs is read with `columns`, never the JSON columns)."""
    configs: Mapping[str, str] = field(default_factory=dict)
    """``config_json`` replacements by session id (`with_configs`)."""

    @cached_property
    def table(self) -> pa.Table:
        """Every column of ``sessions.parquet``."""
        return read_parquet(self.sessions_table)

    def columns(self, names: Sequence[str]) -> pa.Table:
        """The columns ``names`` of ``sessions.parquet`` that it has (a column read)."""
        return _read_columns(self.sessions_table, names)

    @property
    def sessions_table(self) -> Path:
        """``<path>/tables/sessions.parquet``."""
        return self.path / SESSIONS_TABLE

    @cached_property
    def sessions(self) -> tuple[SessionEntry, ...]:
        """Every listed session with its row (None: no row) and steps table path."""
        rows = {str(row["session_id"]): row for row in self.table.to_pylist()}
        for sid, text in self.configs.items():
            if sid in rows:
                rows[sid] = {**rows[sid], "config_json": text}
        return tuple(
            SessionEntry(
                session_id=sid, row=rows.get(sid), steps_path=steps_table_path(self.path, sid)
            )
            for sid in self.manifest.sessions
        )

    def file(self, rel: str) -> Path:
        """Absolute path of a listed file (checked to stay inside the dataset)."""
        return dataset_path(self.path, rel)

    def file_problem(self, rel: str) -> str | None:
        """The problem of a listed file (missing, or not of the listed size; one ``stat``),
        None when it is fine or not listed."""
        entry = self.manifest.files.get(rel)
        return None if entry is None else _stat_problem(self.path, rel, entry.bytes)

    def require_intact(self) -> None:
        """Raise DatasetError (with a hint to run `phri dataset verify`) when a listed session
        has no row (vectorised)."""
        if self.checked.num_rows == len(self.manifest.sessions):
            return  # unique rows, each of a listed session (`check_sessions_table`): all there
        listed = self.manifest.session_ids
        absent = pc.invert(pc.is_in(listed, value_set=self.checked.column("session_id")))
        if pc.any(absent).as_py():
            first = pc.filter(listed, absent).to_pylist()[:5]
            raise DatasetError(f"{self.sessions_table}: no row for listed sessions {first}")

    def __iter__(self) -> Iterator[SessionEntry]:
        return iter(self.sessions)

    def __len__(self) -> int:
        return len(self.manifest.sessions)

    @cached_property
    def _by_id(self) -> dict[str, SessionEntry]:
        return {entry.session_id: entry for entry in self.sessions}

    def session(self, session_id: str) -> SessionEntry:
        """The entry of `session_id`; DatasetError if the dataset does not list it."""
        try:
            return self._by_id[session_id]
        except KeyError:
            raise DatasetError(f"{self.path / MANIFEST_NAME}: no session {session_id!r}") from None

    def check_session(self, session_id: str) -> None:
        """Raise DatasetError if the session cannot be evaluated (no row, missing or unreadable
        steps table, steps of another session, NaN/inf in any numeric column)."""
        entry = self.session(session_id)
        if entry.row is None:
            raise DatasetError(
                f"{self.sessions_table}: session {session_id!r} is listed in dataset.json "
                "but has no row"
            )
        if not entry.task:
            raise DatasetError(
                f"{self.sessions_table}: session {session_id!r}: field 'task' is empty"
            )
        check_steps_finite(entry.steps_path, session_id)
        problem = self.file_problem(entry.steps_path.relative_to(self.path).as_posix())
        if problem is not None:
            raise DatasetError(problem)

    def steps(self, session_id: str) -> StepBlock:
        """All 1 kHz samples of a session (n rows, see `StepBlock` for shapes and units)."""
        entry = self.session(session_id)
        sid, block = read_steps_table(entry.steps_path)
        if sid and sid != session_id:
            raise DatasetError(f"{entry.steps_path}: holds session {sid!r}, not {session_id!r}")
        return block

    def feedback_table(self, name: str) -> pa.Table:
        """The feedback table ``name`` (``comparisons``, ``demonstrations`` or ``estops``;
        `phri_data.store.feedback_tables` gives its columns): read when ``dataset.json`` lists
        it, else empty with its schema (no feedback of that kind, or format < 2.1.0)."""
        kinds = {t.name: kind for kind, t in FEEDBACK_TABLES.items()}
        if name not in kinds:
            raise DatasetError(
                f"{self.path}: no feedback table {name!r}; tables: {', '.join(kinds)}"
            )
        table = FEEDBACK_TABLES[kinds[name]]
        if table.rel not in self.manifest.files:
            return empty_table(kinds[name])
        return read_parquet(self.file(table.rel), table.schema)

    def feedback(self, session_id: str) -> list[Feedback]:
        """The comparisons, demonstrations and e-stops of one session, each kind in the order
        the session gave them, ordered by `feedback_time_ns` (ties: comparison, demonstration,
        e-stop)."""
        self.session(session_id)
        return list(self.feedback_by_session().get(session_id, ()))

    def feedback_by_session(self) -> Mapping[str, tuple[Feedback, ...]]:
        """Every session's feedback records (session id -> records in `feedback`'s order),
        from one read of each feedback table, kept; sessions without feedback are absent."""
        return self._feedback_by_session

    @cached_property
    def _feedback_by_session(self) -> Mapping[str, tuple[Feedback, ...]]:
        found: dict[str, list[Feedback]] = {}
        for kind, table in FEEDBACK_TABLES.items():
            if table.rel in self.manifest.files:
                for sid, rec in read_feedback_table(self.file(table.rel), kind, missing_ok=False):
                    found.setdefault(sid, []).append(rec)
        return MappingProxyType(
            {sid: tuple(sorted(recs, key=feedback_order)) for sid, recs in found.items()}
        )

    def with_configs(self, configs: Mapping[str, str]) -> Dataset:
        """The same dataset with the ``config_json`` of some sessions replaced (session id ->
        JSON `SessionConfig`), e.g. real sessions given their participants' twins."""
        return Dataset(self.path, self.manifest, self.checked, {**self.configs, **configs})

    def config(self, session_id: str) -> SessionConfig:
        """The session's resolved `SessionConfig` from its ``config_json`` column."""
        entry = self.session(session_id)
        row = entry.row or {}
        return parse_session_config(row.get("config_json"), f"{self.sessions_table}", session_id)


def open_dataset(path: str | os.PathLike[str]) -> Dataset:
    """Open and check the dataset at `path` (see the module docstring)."""
    root = Path(path)
    if not root.is_dir():
        raise DatasetError(f"{root}: not a directory")
    if not (root / MANIFEST_NAME).is_file():
        raise DatasetError(f"{root}: not a phri-data dataset (no {MANIFEST_NAME})")
    manifest = read_manifest(root)
    if manifest.legacy:  # the file table's session rows are checked when read
        ids = manifest.session_ids
        plain = pc.match_substring_regex(ids, r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
        bad = pc.or_(pc.invert(plain), pc.match_substring(ids, ".."))
        if pc.any(bad).as_py():
            try:
                check_session_id(pc.filter(ids, bad)[0].as_py())
            except DatasetError as err:
                raise DatasetError(f"{root / MANIFEST_NAME}: {err}") from err
    if SESSIONS_TABLE not in manifest.files:
        raise DatasetError(f"{root / MANIFEST_NAME}: does not list {SESSIONS_TABLE}")
    for rel in DATASET_TABLES:
        entry = manifest.files.get(rel)
        problem = None if entry is None else _stat_problem(root, rel, entry.bytes)
        if problem is not None:
            raise DatasetError(problem)
    table_path = root / SESSIONS_TABLE
    if not table_path.is_file():
        raise DatasetError(f"{table_path}: table not found")
    try:
        schema = pq.read_schema(table_path)
    except (pa.ArrowException, OSError) as err:
        raise DatasetError(f"{table_path}: not a readable Parquet file: {err}") from err
    numeric = [f.name for f in schema if _numeric(f.type)]
    checked = _read_columns(table_path, [*REQUIRED_SESSION_COLUMNS, *numeric])
    check_sessions_table(checked, manifest, table_path)
    return Dataset(path=root, manifest=manifest, checked=checked)


def open_intact(path: str | os.PathLike[str]) -> Dataset:
    """`open_dataset`, then `Dataset.require_intact`: what info, sql, merge and split need."""
    dataset = open_dataset(path)
    dataset.require_intact()
    return dataset


def _numeric(dtype: pa.DataType) -> bool:
    while pa.types.is_list(dtype) or pa.types.is_fixed_size_list(dtype):
        dtype = dtype.value_type
    return bool(pa.types.is_floating(dtype))


def _read_columns(path: Path, names: Sequence[str]) -> pa.Table:
    """The columns ``names`` (those present, in file order) of a Parquet table."""
    if not path.is_file():
        raise DatasetError(f"{path}: table not found")
    try:
        present = pq.read_schema(path).names
        return pq.read_table(path, columns=[n for n in present if n in set(names)])
    except (pa.ArrowException, OSError) as err:
        raise DatasetError(f"{path}: not a readable Parquet file: {err}") from err


def _stat_problem(root: Path, rel: str, size: int) -> str | None:
    """The problem of one listed file (missing, or not ``size`` bytes), else None."""
    hint = f"(run `phri dataset verify {root}`)"
    path = dataset_path(root, rel)
    if not path.is_file():
        return f"{path}: listed in {MANIFEST_NAME} but missing {hint}"
    if (actual := path.stat().st_size) != size:
        return f"{path}: {actual} bytes, {MANIFEST_NAME} says {size} {hint}"
    return None


def check_steps_finite(path: Path, session_id: str) -> None:
    """Raise DatasetError naming file, column and row if a numeric steps column is not finite."""
    if not path.is_file():
        raise DatasetError(f"{path}: table not found (steps of session {session_id!r})")
    try:
        schema = pq.read_schema(path)
    except (pa.ArrowException, OSError) as err:
        raise DatasetError(f"{path}: not a readable Parquet file: {err}") from err
    missing = [c for c in FINITE_COLUMNS if c not in schema.names]
    if missing:
        raise DatasetError(f"{path}: missing columns {missing}")
    table = read_parquet(path)
    for name in FINITE_COLUMNS:
        if table.column(name).null_count:
            raise DatasetError(f"{path}: column {name!r} has null rows")
        values = _flat_numbers(table.column(name))
        bad = np.flatnonzero(~np.isfinite(values.reshape(len(table), -1)).all(axis=1))
        if bad.size:
            r = int(bad[0])
            value = table.column(name)[r].as_py()
            raise DatasetError(
                f"{path}: column {name!r} is not finite in {bad.size} rows "
                f"(first: row {r}, value {value})"
            )


def parse_session_config(text: Any, where: str, session_id: str) -> SessionConfig:
    """A `SessionConfig` from its JSON (`SessionConfig.to_dict`); DatasetError on bad content."""
    prefix = f"{where}: session {session_id!r}: field 'config_json'"
    if not isinstance(text, str) or not text:
        raise DatasetError(f"{prefix} is missing (the session cannot be re-simulated)")
    try:
        obj = json.loads(text)
    except json.JSONDecodeError as err:
        raise DatasetError(f"{prefix} is not JSON: {err.msg}") from err
    if not isinstance(obj, dict):
        raise DatasetError(f"{prefix} must be a JSON object")
    names = {f.name for f in dataclasses.fields(SessionConfig)}
    unknown = sorted(set(obj) - names)
    if unknown:
        raise DatasetError(f"{prefix} has unknown keys {unknown}")
    overrides = obj.get("human_overrides", {})
    if not isinstance(overrides, dict) or not all(
        isinstance(v, int | float) and math.isfinite(v) for v in overrides.values()
    ):
        raise DatasetError(f"{prefix}: human_overrides = {overrides!r} is not a map of numbers")
    obj["human_overrides"] = {str(k): float(v) for k, v in overrides.items()}
    params = obj.get("learner_params", {})
    if not isinstance(params, dict) or not all(isinstance(v, str) for v in params.values()):
        raise DatasetError(f"{prefix}: learner_params = {params!r} is not a map of texts")
    try:
        config = session_config_from_dict(obj)
    except ConfigError as err:
        raise DatasetError(f"{prefix}: {err}") from err
    if config.session_id != session_id:
        raise DatasetError(f"{prefix}: session_id = {config.session_id!r} does not match")
    return config


def check_config(config: SessionConfig, where: str) -> None:
    """Raise DatasetError if the registries cannot build `config` (unknown task, human or
    profile, bad human parameter), so that a session that cannot be re-simulated is found up
    front."""
    from phri_data.humans import HUMANS
    from phri_data.learners.profiles import PROFILES
    from phri_data.tasks import TASKS

    try:
        TASKS.get(config.task)
        PROFILES.get(config.profile)
        HUMANS.get(config.human)(**dict(config.human_overrides))
    except PhriDataError as err:
        raise DatasetError(f"{where}: session {config.session_id!r}: {err}") from err
    except TypeError as err:
        raise DatasetError(
            f"{where}: session {config.session_id!r}: human_overrides: {err}"
        ) from err


def _flat_numbers(column: pa.ChunkedArray) -> np.ndarray:
    arr = column.combine_chunks()
    while pa.types.is_fixed_size_list(arr.type) or pa.types.is_list(arr.type):
        arr = arr.flatten()
    if arr.null_count:
        arr = arr.fill_null(float("nan"))
    return np.asarray(arr.to_numpy(zero_copy_only=False), dtype=np.float64)
