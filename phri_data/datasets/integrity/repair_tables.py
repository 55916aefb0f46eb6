"""Step 5 of `phri dataset repair`: the sessions, corrections, plans and feedback tables.

A table that is missing, unreadable, lacks columns or changed since ``dataset.json`` was written
is *untrusted*: every session's rows are regenerated from its MCAP (`regenerate.session_rows`).
A sessions row of an untrusted but readable table still gives the final-state values when all
its other columns equal the regenerated row (a table a crash left newer than ``dataset.json``:
the recorder's exact values, not extrapolated ones). A dataset with no session gets empty
tables (a recorder killed before its first session ended), so that ``dataset.json`` always
lists all three. Otherwise the rows of each session are checked (sessions: exactly one finite
row; corrections: as many finite rows as its ``n_corrections``, ``t_start_ns <= t_end_ns``;
plans: finite rows, ``t_ns`` non-decreasing) and only the sessions whose rows fail, were added,
or whose MCAP changed are regenerated; every other row is kept as it is. A session that needs
new rows but has no intact MCAP keeps its old rows and is reported as unfixed; a complete
session found on disk whose rows cannot be regenerated (an imported one: its config rebuilds
no simulation) is left unlisted. The three tables are regenerated together (one decode per
session), in the order of the session list; a table whose new content equals the file on disk
is not rewritten. The feedback tables (2.1.0) follow the same rules, except that a dataset may
rightly lack one (no file, no ``dataset.json`` entry: no feedback of that kind); it is written
only once a regenerated session has rows for it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import replace
from types import MappingProxyType
from typing import Any, Final

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from phri_data.datasets.integrity.checks import (
    FEEDBACK_ROW_TABLES,
    ROW_TABLES,
    mcap_rel,
    nonfinite_rows,
)
from phri_data.datasets.integrity.regenerate import (
    FINAL_STATE_COLUMNS,
    SessionRows,
    session_rows,
)
from phri_data.datasets.integrity.repair_files import RepairState
from phri_data.datasets.integrity.verify import Problem
from phri_data.errors import DatasetError, PhriDataError
from phri_data.schema.sessions import SESSIONS_SCHEMA
from phri_data.store.atomic import temporary_path
from phri_data.store.feedback_tables import FEEDBACK_TABLES
from phri_data.store.manifest import sha256_file
from phri_data.store.tables import (
    CORRECTIONS_SCHEMA,
    PLANS_SCHEMA,
    read_rows_table,
    write_rows_table,
)

SCHEMAS: Final = MappingProxyType(
    {
        "sessions": SESSIONS_SCHEMA,
        "corrections": CORRECTIONS_SCHEMA,
        "plans": PLANS_SCHEMA,
        **{table.name: table.schema for table in FEEDBACK_TABLES.values()},
    }
)
_FEEDBACK_KIND: Final = MappingProxyType({t.name: kind for kind, t in FEEDBACK_TABLES.items()})
"""Feedback table view name -> `feedback_kind`."""
_TABLES: Final = MappingProxyType({**ROW_TABLES, **FEEDBACK_ROW_TABLES})
_INVALID: Final = "__invalid__"
"""Key marking an old row with NaN / inf values."""
Rows = dict[str, list[dict[str, Any]]]
"""Rows of one table by session id."""


def repair_tables(s: RepairState) -> None:
    """Check and, where needed, regenerate the dataset-wide tables (module docstring)."""
    old: dict[str, Rows | None] = {}
    why: dict[str, str] = {}
    for name, rel in _TABLES.items():
        old[name], reason = _read(s, name, rel)
        if reason == "missing" and _absent_feedback(s, name):
            reason = ""
        if reason:
            why[name] = reason
    regen = set(s.added) | s.changed_mcaps
    if why:
        regen |= set(s.sessions)
    regen |= _invalid_sessions(s.sessions, old) | _feedback_out_of_step(s, old)
    if not regen and not why:  # a missing table is written even with no session to fill it
        s.validated |= {rel for name, rel in _TABLES.items() if not _absent_feedback(s, name)}
        return
    new: dict[str, Rows] = {name: dict(rows or {}) for name, rows in old.items()}
    for sid in list(s.sessions):
        if sid not in regen:
            continue
        old_row = _first(old["sessions"], sid) if "sessions" not in why else None
        try:
            if not s.complete.get(sid):
                raise DatasetError("its MCAP is incomplete or missing")
            rows = session_rows(s.decode(sid), old_row)
        except PhriDataError as err:
            if sid in s.added:  # found on disk, but without rows it cannot join the dataset
                s.sessions.remove(sid)
                s.added.discard(sid)
                s.backup.note(mcap_rel(sid), f"left unlisted, its rows cannot be rebuilt: {err}")
                continue
            if any(sid not in (new[name] or {}) for name in ("sessions", "plans")):
                s.unfixed.append(Problem(ROW_TABLES["sessions"], f"session {sid!r}: {err}"))
            continue
        if "sessions" in why:
            rows = _recorded_final_state(rows, _first(old["sessions"], sid))
        new["sessions"][sid] = [rows.session]
        new["corrections"][sid] = rows.corrections
        new["plans"][sid] = rows.plans
        for name, kind in _FEEDBACK_KIND.items():
            new[name][sid] = rows.feedback.get(kind, [])
    for name, rel in _TABLES.items():
        ordered = [row for sid in s.sessions for row in new[name].get(sid, [])]
        if not ordered and _absent_feedback(s, name):
            continue  # no feedback of this kind: no table, as the recorder writes it
        _write(s, name, rel, ordered, why.get(name, "rows of some sessions were invalid"))


def _absent_feedback(s: RepairState, name: str) -> bool:
    """Whether ``name`` is a feedback table the dataset rightly lacks: no file and no entry in
    ``dataset.json``."""
    rel = FEEDBACK_ROW_TABLES.get(name)
    return rel is not None and not (s.root / rel).is_file() and rel not in s.manifest.files


def _recorded_final_state(rows: SessionRows, old: dict[str, Any] | None) -> SessionRows:
    """Keep the final-state values of a row of an untrusted sessions table when every other
    column equals the regenerated row: the recorder wrote it (e.g. a table a crash left newer
    than ``dataset.json``), and its values are exact where regenerated ones are extrapolated."""
    if old is None or _INVALID in old:
        return rows
    new = rows.session
    if any(_plain(old.get(k)) != _plain(v) for k, v in new.items() if k not in FINAL_STATE_COLUMNS):
        return rows
    kept = {
        c: old[c]
        for c in FINAL_STATE_COLUMNS
        if isinstance(old.get(c), float) and math.isfinite(old[c])
    }
    return replace(rows, session={**new, **kept})


def _plain(value: Any) -> Any:
    return value.tolist() if isinstance(value, np.ndarray | np.generic) else value


def _read(s: RepairState, name: str, rel: str) -> tuple[Rows | None, str]:
    """(rows by session, "" if trusted / why it is not)."""
    path = s.root / rel
    if not path.is_file():
        return None, "missing"
    try:
        table = pq.read_table(path)
        rows = read_rows_table(path)
    except (pa.ArrowException, OSError, PhriDataError) as err:
        return None, f"unreadable: {' '.join(str(err).split())[:120]}"
    if "session_id" not in table.column_names:
        return None, "no session_id column"
    missing = [f.name for f in SCHEMAS[name] if f.name not in table.column_names]
    bad = _bad_rows(table)
    by_sid: Rows = {}
    for i, row in enumerate(rows):
        if i in bad:
            row[_INVALID] = True  # NaN / inf: dropped unless regenerated
        by_sid.setdefault(str(row["session_id"]), []).append(row)
    entry = s.manifest.files.get(rel)
    if missing:
        return by_sid, f"missing columns {missing}"
    if entry is not None and sha256_file(path) != entry.sha256:
        return by_sid, "changed since dataset.json was written"
    return by_sid, ""


def _bad_rows(table: pa.Table) -> set[int]:
    bad: set[int] = set()
    for name in table.column_names:
        bad |= {int(i) for i in nonfinite_rows(table.column(name))}
    return bad


def _invalid_sessions(sessions: Sequence[str], old: Mapping[str, Rows | None]) -> set[str]:
    out: set[str] = set()
    srows, crows, prows = old["sessions"] or {}, old["corrections"] or {}, old["plans"] or {}
    for sid in sessions:
        row = srows.get(sid, [])
        if len(row) != 1 or _INVALID in row[0]:
            out.add(sid)
            continue
        corrections, plans = crows.get(sid, []), prows.get(sid, [])
        want = row[0].get("n_corrections")
        if want is not None and len(corrections) != want:
            out.add(sid)
        if any(_INVALID in r or r["t_start_ns"] > r["t_end_ns"] for r in corrections):
            out.add(sid)
        if any(_INVALID in r for r in plans) or not _ordered(plans):
            out.add(sid)
        if any(_INVALID in r for name in _FEEDBACK_KIND for r in (old[name] or {}).get(sid, [])):
            out.add(sid)
    return out


def _feedback_out_of_step(s: RepairState, old: Mapping[str, Rows | None]) -> set[str]:
    """Sessions whose intact MCAP holds another number of messages of a feedback topic than the
    table has rows of the session (e.g. a table lost without a ``dataset.json`` entry)."""
    return {
        sid
        for sid in s.sessions
        for name, n in s.feedback_messages.get(sid, {}).items()
        if n != len((old[name] or {}).get(sid, []))
    }


def _ordered(plans: list[dict[str, Any]]) -> bool:
    times = [int(r["t_ns"]) for r in plans]
    return times == sorted(times)


def _first(rows: Rows | None, sid: str) -> dict[str, Any] | None:
    """The session's old sessions row (its only row, or one of identical duplicates), whose
    finite final-state values `session_rows` may keep."""
    found = (rows or {}).get(sid, [])
    if not found:
        return None
    return found[0] if all(_same(found[0], r) for r in found[1:]) else None


def _same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    keys = a.keys() - {_INVALID}
    if keys != b.keys() - {_INVALID}:
        return False
    return all(
        np.array_equal(a[k], b[k]) if isinstance(a[k], np.ndarray) else a[k] == b[k] for k in keys
    )


def _write(s: RepairState, name: str, rel: str, rows: list[dict[str, Any]], why: str) -> None:
    if any(_INVALID in r for r in rows):
        s.unfixed.append(Problem(rel, "invalid rows remain (sessions without an intact MCAP)"))
        rows = [r for r in rows if _INVALID not in r]
    path = s.root / rel
    probe = temporary_path(path)
    try:
        write_rows_table(probe, rows, SCHEMAS[name])
    except (PhriDataError, OSError) as err:
        s.unfixed.append(Problem(rel, f"cannot be regenerated: {err}"))
        return
    if path.is_file() and path.read_bytes() == probe.read_bytes():
        probe.unlink()
        s.validated.add(rel)
        return
    s.backup.install(rel, probe, f"regenerated ({why})")
    s.validated.add(rel)
