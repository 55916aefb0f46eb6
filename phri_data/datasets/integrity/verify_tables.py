"""Content checks of the Parquet tables, for `phri dataset verify` (one line per problem).

Each function takes an already-read table and returns problem lines without the file name
(the caller prefixes it). Checks (docs/format.md layout):

* steps (`check_steps`): the `STEPS_SCHEMA` columns, one session id (the file's), no nulls,
  ``t_ns`` strictly increasing, every number finite;
* sessions (`check_sessions`): required columns, unique ids, one row per listed session and no
  other, finite numbers, ``n_steps`` >= 0;
* corrections (`check_corrections`): rows only of listed sessions, as many per session as its
  ``n_corrections``, ``t_start_ns <= t_end_ns``, finite numbers;
* plans (`check_plans`): rows only of listed sessions, ``t_ns`` non-decreasing per session,
  finite numbers (a session may have no plan, e.g. an imported reference trajectory).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc

from phri_data.datasets.integrity.checks import REQUIRED_SESSION_COLUMNS, nonfinite_problems
from phri_data.store.tables import CORRECTIONS_SCHEMA, PLANS_SCHEMA, STEPS_SCHEMA


def check_steps(table: pa.Table, session_id: str) -> list[str]:
    """Problems of one session's steps table (see module docstring)."""
    missing = [f.name for f in STEPS_SCHEMA if f.name not in table.column_names]
    if missing:
        return [f"missing columns {missing}"]
    out = []
    wrong = [f.name for f in STEPS_SCHEMA if not table.schema.field(f.name).type.equals(f.type)]
    if wrong:
        out.append(f"columns {wrong} do not have the steps table types")
    nulls = [name for name in table.column_names if table.column(name).null_count]
    if nulls:
        out.append(f"columns {nulls} hold nulls")
    ids = pc.unique(table.column("session_id")).to_pylist()
    if ids and ids != [session_id]:
        out.append(f"holds session ids {ids[:3]}, not only {session_id!r}")
    t = np.asarray(table.column("t_ns").to_numpy(), dtype=np.int64) if not wrong else None
    if t is not None and t.size > 1:
        steps = np.diff(t)
        if not (steps > 0).all():
            i = int(np.argmin(steps > 0))
            out.append(f"t_ns does not increase at row {i + 1} ({t[i]} then {t[i + 1]})")
    return out + nonfinite_problems(table)


def check_sessions(table: pa.Table, listed: Sequence[str]) -> list[str]:
    """Problems of tables/sessions.parquet against the manifest's session list."""
    missing = [c for c in REQUIRED_SESSION_COLUMNS if c not in table.column_names]
    if missing:
        return [f"missing columns {missing}"]
    out = []
    counts = Counter(table.column("session_id").to_pylist())
    dupes = sorted(str(s) for s, n in counts.items() if n > 1)
    if dupes:
        out.append(f"duplicate session ids {dupes[:5]}")
    extra = sorted(str(s) for s in set(counts) - set(listed))
    if extra:
        out.append(f"rows of sessions not listed in dataset.json: {extra[:5]}")
    absent = sorted(set(listed) - set(counts))
    if absent:
        out.append(f"no row for listed sessions {absent[:5]}")
    if "n_steps" in table.column_names:
        negative = [
            r["session_id"]
            for r in table.select(["session_id", "n_steps"]).to_pylist()
            if r["n_steps"] is not None and r["n_steps"] < 0
        ]
        if negative:
            out.append(f"negative n_steps for sessions {negative[:5]}")
    return out + nonfinite_problems(table)


def check_corrections(table: pa.Table, n_corrections: Mapping[str, Any]) -> list[str]:
    """Problems of tables/corrections.parquet; ``n_corrections`` maps every listed session to
    its sessions-table count (None: unknown, not compared)."""
    out = _schema_problems(table, CORRECTIONS_SCHEMA)
    if out:
        return out
    per = Counter(table.column("session_id").to_pylist())
    out += _unknown_sessions(per, n_corrections)
    for sid, want in n_corrections.items():
        if want is not None and per.get(sid, 0) != want:
            out.append(f"{per.get(sid, 0)} rows for session {sid!r}, its n_corrections is {want}")
    rows = table.select(["session_id", "t_start_ns", "t_end_ns"]).to_pylist()
    backwards = [r["session_id"] for r in rows if r["t_start_ns"] > r["t_end_ns"]]
    if backwards:
        out.append(f"t_start_ns > t_end_ns in sessions {sorted(set(backwards))[:5]}")
    return out + nonfinite_problems(table)


def check_plans(table: pa.Table, listed: Sequence[str]) -> list[str]:
    """Problems of tables/plans.parquet against the listed sessions."""
    out = _schema_problems(table, PLANS_SCHEMA)
    if out:
        return out
    per = Counter(table.column("session_id").to_pylist())
    out += _unknown_sessions(per, listed)
    last: dict[str, int] = {}
    unordered: set[str] = set()
    for r in table.select(["session_id", "t_ns"]).to_pylist():
        sid, t = r["session_id"], r["t_ns"]
        if t < last.get(sid, t):
            unordered.add(sid)
        last[sid] = t
    if unordered:
        out.append(f"t_ns decreases within sessions {sorted(unordered)[:5]}")
    return out + nonfinite_problems(table)


def check_feedback_rows(table: pa.Table, schema: pa.Schema, listed: Sequence[str]) -> list[str]:
    """Problems of a feedback table (comparisons, demonstrations, estops; format 2.1.0): its
    columns, rows only of listed sessions, ``index`` 0, 1, ... per session, finite numbers."""
    out = _schema_problems(table, schema)
    if out:
        return out
    per = Counter(table.column("session_id").to_pylist())
    out += _unknown_sessions(per, listed)
    seen: Counter[str] = Counter()
    misnumbered: set[str] = set()
    for r in table.select(["session_id", "index"]).to_pylist():
        if r["index"] != seen[r["session_id"]]:
            misnumbered.add(r["session_id"])
        seen[r["session_id"]] += 1
    if misnumbered:
        out.append(f"index is not 0, 1, ... in sessions {sorted(misnumbered)[:5]}")
    return out + nonfinite_problems(table)


def _schema_problems(table: pa.Table, schema: pa.Schema) -> list[str]:
    missing = [f.name for f in schema if f.name not in table.column_names]
    if missing:
        return [f"missing columns {missing}"]
    nulls = [f.name for f in schema if table.column(f.name).null_count]
    return [f"columns {nulls} hold nulls"] if nulls else []


def _unknown_sessions(
    per: Mapping[str, int], listed: Mapping[str, Any] | Sequence[str]
) -> list[str]:
    extra = sorted(str(s) for s in set(per) - set(listed))
    return [f"rows of sessions not listed in dataset.json: {extra[:5]}"] if extra else []
