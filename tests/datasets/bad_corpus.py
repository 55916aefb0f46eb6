"""The corpus of bad datasets every `phri dataset` command must refuse in one line, each built
from one small *recorded* dataset.

``record_small(out)`` records 2 sessions of cup/none (3 s, seed 0) with the real recorder;
``build(name, source, dest)`` copies it to ``dest`` and applies one damage. Every case says what
`phri dataset verify` must name (``expect``), whether `repair` leaves a clean dataset
(``fixable``) and which commands cannot see the damage because they never read the damaged
bytes (``unseen_by``): info and sql read the manifest and the sessions table only (no per-session
file, not even a stat), evaluate reads the tables, so a flipped bit inside an MCAP is only found
by verify and by the commands that copy the file (merge, split check every checksum).

Run ``python tests/datasets/bad_corpus.py OUTDIR`` to write the whole corpus to a folder.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from phri_data.recorders.config import RecordConfig
from phri_data.recorders.record import record_dataset
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.file_table import FileEntry
from phri_data.store.manifest import Manifest, read_manifest, sha256_file
from phri_data.store.paths import FILE_TABLE

SESSIONS = ("cup-none-rational-s0-0000", "cup-none-rational-s0-0001")
S0, S1 = SESSIONS
CONFIG = RecordConfig(
    task="cup", learner="none", human="rational", sessions=2, seed=0, duration_s=3.0
)


@dataclass(frozen=True)
class Case:
    """One bad dataset: what verify must report, and what repair can fix."""

    name: str
    damage: Callable[[Path], None]
    expect: tuple[str, ...]
    """Substrings that must appear in verify's output."""
    fixable: bool
    """repair leaves a dataset that verifies clean."""
    unseen_by: frozenset[str] = frozenset()
    """Commands that do not read the damaged bytes and may therefore succeed."""


def record_small(out: Path) -> Path:
    """Record the corpus's source dataset (2 x cup/none, 3 s, seed 0) at ``out``."""
    record_dataset([CONFIG], out, jobs=1, name="corpus")
    return out


def tree_hashes(root: Path) -> dict[str, str]:
    """sha256 of every file under ``root`` (to prove a command modified nothing)."""
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def rehash(root: Path, *rels: str) -> None:
    """Update the manifest's entries of ``rels`` (a self-consistent careless edit)."""

    def edit(obj: dict[str, Any]) -> None:
        for rel in rels:
            obj["files"][rel] = {
                "sha256": sha256_file(root / rel),
                "bytes": (root / rel).stat().st_size,
            }

    edit_manifest(root, edit)


def edit_manifest(root: Path, edit: Callable[[dict[str, Any]], None]) -> None:
    """Apply ``edit`` to the manifest seen as one format-1.x-like object (the head's fields,
    ``sessions``: the id list, ``files``: {path: {"sha256", "bytes"}}) and write it back as it
    is, unchecked, in the layout of its (edited) ``format_version``: a 1.x dataset.json with
    the lists inside, or a 2.x head naming a rewritten file table (with the edited lists)."""
    path = root / "dataset.json"
    m = read_manifest(root)
    obj: dict[str, Any] = json.loads(path.read_text())
    for key in ("session_count", "file_count", "file_table"):
        obj.pop(key, None)
    files = {p: {"sha256": e.sha256, "bytes": e.bytes} for p, e in m.files.items()}
    obj.update(sessions=list(m.sessions), files=files)
    edit(obj)
    if str(obj.get("format_version", "")).startswith("1."):
        (root / FILE_TABLE).unlink(missing_ok=True)
    else:
        sessions, listed = obj.pop("sessions"), obj.pop("files")
        entries = {p: FileEntry(sha256=e["sha256"], bytes=e["bytes"]) for p, e in listed.items()}
        table = Manifest(name="", generator={}, sessions=tuple(sessions), files=entries)
        pq.write_table(table.file_table(), root / FILE_TABLE)
        ref = {"path": FILE_TABLE, "bytes": (root / FILE_TABLE).stat().st_size}
        ref["sha256"] = sha256_file(root / FILE_TABLE)
        obj.update(session_count=len(sessions), file_count=len(listed), file_table=ref)
    path.write_text(json.dumps(obj, indent=2, sort_keys=True))


def set_value(path: Path, column: str, row: int, value: float) -> None:
    """Write ``value`` into one number of a (list) column with pyarrow (the package refuses)."""
    table = pq.read_table(path)
    col = table.column(column).combine_chunks()
    if pa.types.is_fixed_size_list(col.type):
        width = col.type.list_size
        flat = np.array(col.flatten().to_numpy(), dtype=np.float64, copy=True)
        flat[row * width] = value
        new = pa.FixedSizeListArray.from_arrays(pa.array(flat), width)
    else:
        values = col.to_pylist()
        values[row] = value
        new = pa.array(values, col.type)
    pq.write_table(table.set_column(table.column_names.index(column), column, new), path)


def _truncate(root: Path) -> None:
    path = root / "sessions" / f"{S1}.mcap"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 6 // 10])


def _bitflip(root: Path) -> None:
    path = root / "sessions" / f"{S0}.mcap"
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x20  # inside the compressed data of a middle chunk
    path.write_bytes(bytes(data))


def _delete_parquet(root: Path) -> None:
    (root / "tables" / "steps" / f"{S1}.parquet").unlink()


def _missing_listed(root: Path) -> None:
    (root / "sessions" / f"{S0}.mcap").unlink()


def _unsafe_paths(root: Path) -> None:
    def edit(obj: dict[str, object]) -> None:
        files = obj["files"]
        assert isinstance(files, dict)
        files["../outside.parquet"] = {"sha256": "0" * 64, "bytes": 1}
        files["/etc/passwd"] = {"sha256": "0" * 64, "bytes": 1}

    edit_manifest(root, edit)


def _newer_format(root: Path) -> None:
    edit_manifest(root, lambda obj: obj.update(format_version="3.0.0"))


def _nan_inf(root: Path) -> None:
    set_value(root / "tables" / "sessions.parquet", "effort_l2_Nm", 0, float("nan"))
    set_value(root / "tables" / "steps" / f"{S1}.parquet", "tau_human_Nm", 1234, float("inf"))
    rehash(root, "tables/sessions.parquet", f"tables/steps/{S1}.parquet")


def _duplicate_ids(root: Path) -> None:
    path = root / "tables" / "sessions.parquet"
    table = pq.read_table(path)
    pq.write_table(pa.concat_tables([table, table.slice(0, 1)]), path)
    rehash(root, "tables/sessions.parquet")


def _zero_bytes(root: Path) -> None:
    (root / "tables" / "steps" / f"{S0}.parquet").write_bytes(b"")


NOT_IN_MCAP = frozenset({"evaluate"})
"""evaluate reads the tables, never the MCAPs."""
NO_SESSION_FILE = frozenset({"info", "sql"})
"""info and sql (on ``sessions``) open no per-session file, not even with a stat: a session's
own files are checked by the commands that use them (evaluate, merge, split) and by verify."""
CASES: dict[str, Case] = {
    c.name: c
    for c in (
        Case(
            "truncated_mcap",
            _truncate,
            (f"sessions/{S1}.mcap", "truncated"),
            False,
            NOT_IN_MCAP | NO_SESSION_FILE,
        ),
        Case(
            "bitflip_chunk",
            _bitflip,
            (f"sessions/{S0}.mcap", "CRC mismatch", "sha256 differs"),
            False,
            NOT_IN_MCAP | NO_SESSION_FILE,
        ),
        Case(
            "deleted_parquet",
            _delete_parquet,
            (f"tables/steps/{S1}.parquet", "missing"),
            True,
            NO_SESSION_FILE,
        ),
        Case(
            "missing_listed_file",
            _missing_listed,
            (f"sessions/{S0}.mcap", "missing"),
            False,
            NOT_IN_MCAP | NO_SESSION_FILE,
        ),
        Case("unsafe_paths", _unsafe_paths, ("'../outside.parquet'", "'/etc/passwd'"), True),
        Case("newer_format", _newer_format, ("3.0.0", "newer", FORMAT_VERSION), False),
        Case(
            "nan_inf",
            _nan_inf,
            ("'effort_l2_Nm' is NaN or infinite", "'tau_human_Nm' is NaN or infinite"),
            True,
        ),
        Case("duplicate_session_ids", _duplicate_ids, ("duplicate session ids", S0), True),
        Case(
            "zero_byte_file",
            _zero_bytes,
            (f"tables/steps/{S0}.parquet", "0 bytes"),
            True,
            NO_SESSION_FILE,
        ),
    )
}


def build(name: str, source: Path, dest: Path) -> Path:
    """Copy the recorded ``source`` to ``dest`` and apply case ``name``."""
    shutil.copytree(source, dest)
    CASES[name].damage(dest)
    return dest


if __name__ == "__main__":  # pragma: no cover - a tool for looking at the corpus by hand
    out = Path(sys.argv[1])
    src = record_small(out / "_source")
    for case in CASES:
        build(case, src, out / case)
        print(out / case)
