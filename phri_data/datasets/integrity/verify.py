"""`phri dataset verify`: check everything a dataset holds, reporting each problem with its file.

1. The manifest, entry by entry (`lenient_manifest`): ``dataset.json``'s fields and format
   version, the file table against its checksum and row by row: paths (no ``..``, no absolute
   paths, no symlink out of the dataset), sizes, checksums, session ids.
2. Every listed file: present, the listed size and sha256; then its content:
   MCAPs with `check_mcap` (summary, chunk CRCs, every chunk's start and end time and every
   message index entry against the messages inside, the topics of docs/format.md and schema names,
   profile ``ros2``, the ``session`` Metadata naming the file's session, the ``config.json``
   attachment); Parquet tables with `verify_tables`. A session MCAP must meet the project's
   policy too (Statistics, chunk and message indexes, ...): what `check_mcap` reports as policy,
   apart from damage, is a problem here like damage.
3. The tables against the manifest and each other: one sessions row per listed session, each
   session's MCAP and steps table listed, ``n_steps`` = steps rows = /joint_states messages,
   corrections per session = ``n_corrections``; feedback rows per session (2.1.0) = messages
   of the kind's topic in the session's MCAP, and a table listed wherever there are any.
4. Files on disk that the manifest does not list: a damaged session MCAP (e.g. the one a crash
   interrupted) is a problem; anything else, and a session MCAP that `repair` recovered, is a
   note. ``.repair-backup/`` is ignored.

Files are checked in a thread pool (hashing, zstd, CRC-32 and Parquet decoding release the GIL),
each read once through ``mmap``. Problems come back sorted by file; nothing is written.
"""

from __future__ import annotations

import hashlib
import mmap
import os
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from contextlib import contextmanager, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import pyarrow as pa
import pyarrow.parquet as pq

from phri_data.datasets.integrity.checks import (
    BACKUP_DIR,
    ROW_TABLES,
    mcap_rel,
    session_of,
    steps_rel,
)
from phri_data.datasets.integrity.manifest_check import lenient_manifest
from phri_data.datasets.integrity.verify_feedback import (
    feedback_cross_checks,
    feedback_message_counts,
)
from phri_data.datasets.integrity.verify_tables import (
    check_corrections,
    check_plans,
    check_sessions,
    check_steps,
)
from phri_data.errors import DatasetError
from phri_data.schema.topics import DEFERRED_TOPICS, OPTIONAL_TOPICS, TOPICS
from phri_data.store.atomic import is_temporary
from phri_data.store.file_table import FileEntry
from phri_data.store.manifest import Manifest, check_format_version, scan_files
from phri_data.store.mcapfile.check import McapCheck, check_mcap
from phri_data.store.mcapfile.records import Buffer
from phri_data.store.mcapfile.recovery import lost_data
from phri_data.store.paths import MANIFEST_NAME, dataset_path

EXPECTED_TOPICS: Final = {t.name: t.schema_name for t in TOPICS}
"""Topic -> schema name of every channel a session MCAP has (`OPTIONAL_TOPICS` may be missing)."""
BASE_TOPICS: Final = {k: v for k, v in EXPECTED_TOPICS.items() if k not in DEFERRED_TOPICS}
"""Topic -> schema name of the channels every session MCAP of this version has: the
`DEFERRED_TOPICS` (feedback) exist only in a session with feedback of their kind."""
ProgressCallback = Callable[[int, int], None]


@dataclass(frozen=True, order=True)
class Problem:
    """One finding: the dataset-relative file it concerns and what is wrong."""

    file: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}: {self.message}"


@dataclass
class VerifyReport:
    """Problems (make verify exit 1) and notes (informational) of one dataset."""

    root: Path
    problems: list[Problem] = field(default_factory=list)
    notes: list[Problem] = field(default_factory=list)
    files: int = 0
    bytes: int = 0

    @property
    def ok(self) -> bool:
        return not self.problems


@dataclass
class _Result:
    rel: str
    problems: list[str] = field(default_factory=list)
    facts: dict[str, Any] = field(default_factory=dict)
    bytes: int = 0


def verify_dataset(
    root: str | os.PathLike[str], progress: ProgressCallback | None = None, jobs: int = 0
) -> VerifyReport:
    """Verify the dataset at ``root`` (module docstring); DatasetError only when ``root`` is not
    a dataset at all. ``jobs``: worker threads (0: min(4, CPUs))."""
    base = Path(root)
    if not base.is_dir():
        raise DatasetError(f"{base}: not a directory")
    report = VerifyReport(root=base)
    mc = lenient_manifest(base)
    if not mc.exists and not ((base / "sessions").is_dir() or (base / "tables").is_dir()):
        raise DatasetError(f"{base}: not a phri-data dataset (no {MANIFEST_NAME})")
    report.problems += [Problem(MANIFEST_NAME, p) for p in mc.problems]
    if mc.fatal:
        return report
    manifest = mc.manifest or Manifest(name="", generator={}, sessions=(), files={})
    listed = dict(sorted(manifest.files.items()))
    on_disk = scan_files(base)
    unlisted = [rel for rel in on_disk if rel not in listed]
    tasks: list[tuple[str, FileEntry | None]] = [*listed.items()]
    tasks += [(rel, None) for rel in unlisted if rel.endswith(".mcap")]
    results = _run(base, tasks, progress, jobs)
    for res in results:
        report.files += 1
        report.bytes += res.bytes
        if res.rel in listed and res.facts.get("recovered"):
            res.problems.append("recovered from a damaged file: some of the session's data is lost")
        target = report.problems if res.rel in listed else report.notes
        if res.rel not in listed and res.problems:
            target = report.problems
        target += [Problem(res.rel, p) for p in res.problems]
        if res.rel not in listed and not res.problems:
            recovered = res.facts.get("recovered", False)
            what = "a session MCAP recovered by repair" if recovered else "a valid MCAP"
            report.notes.append(Problem(res.rel, f"not listed in {MANIFEST_NAME} ({what})"))
    report.notes += [
        Problem(rel, f"not listed in {MANIFEST_NAME}")
        for rel in unlisted
        if not rel.endswith(".mcap")
    ]
    report.notes += [
        Problem(p.relative_to(base).as_posix(), "leftover temporary file of an interrupted write")
        for p in sorted(base.rglob("*"))
        if p.is_file() and is_temporary(p) and BACKUP_DIR not in p.parts
    ]
    facts = {res.rel: res.facts for res in results if res.rel in listed}
    report.problems += _cross_checks(manifest, facts)
    report.problems.sort()
    return report


def _run(
    base: Path,
    tasks: list[tuple[str, FileEntry | None]],
    progress: ProgressCallback | None,
    jobs: int,
) -> list[_Result]:
    workers = jobs or min(4, os.cpu_count() or 1)
    total = len(tasks)
    if progress:
        progress(0, total)
    out: list[_Result] = []
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        for i, res in enumerate(pool.map(lambda t: _check_file(base, *t), tasks)):
            out.append(res)
            if progress:
                progress(i + 1, total)
    return out


@contextmanager
def _mapped(path: Path) -> Iterator[Buffer]:
    """The file's bytes: an mmap for MCAPs (possibly large, read in chunk-sized pieces), the
    whole content for anything else (Parquet readers keep references to their buffer)."""
    with path.open("rb") as f:
        if os.fstat(f.fileno()).st_size == 0 or path.suffix != ".mcap":
            yield f.read()
            return
        buf = mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            yield buf
        finally:
            with suppress(BufferError):  # a view is still alive: it closes when freed
                buf.close()


def _check_file(base: Path, rel: str, entry: FileEntry | None) -> _Result:
    res = _Result(rel)
    try:
        path = dataset_path(base, rel)
        if not path.is_file():
            res.problems.append(f"listed in {MANIFEST_NAME} but missing")
            return res
        with _mapped(path) as buf:
            res.bytes = len(buf)
            if entry is not None:
                if len(buf) != entry.bytes:
                    res.problems.append(f"{len(buf)} bytes, {MANIFEST_NAME} says {entry.bytes}")
                elif hashlib.sha256(buf).hexdigest() != entry.sha256:
                    res.problems.append(f"sha256 differs from {MANIFEST_NAME} (file changed)")
            _check_content(buf, rel, res)
    except (DatasetError, OSError) as err:
        res.problems.append(str(err))
    return res


def _check_content(buf: Buffer, rel: str, res: _Result) -> None:
    sid = session_of(rel)
    if rel.endswith(".mcap"):
        _check_session_mcap(buf, rel, sid, res)
        return
    if not rel.endswith(".parquet"):
        return
    try:
        table = pq.read_table(pa.BufferReader(pa.py_buffer(buf)))
    except (pa.ArrowException, OSError, ValueError) as err:
        res.problems.append(f"not a readable Parquet file ({len(buf)} bytes): {err}")
        return
    res.facts["table"] = table
    if sid is not None:
        res.problems += check_steps(table, sid)


def check_session_mcap(buf: Buffer, rel: str) -> McapCheck:
    """`check_mcap` of a session MCAP (profile ``ros2``) with its topics as policy findings: every
    channel of `EXPECTED_TOPICS` with its schema, none other; one of `OPTIONAL_TOPICS` may be
    missing (a file of an older format). Skipped when damage left no channel to compare."""
    check = check_mcap(buf, rel, profile="ros2")
    if check.problems and not check.topics:
        return check  # damage hides the channels (e.g. a truncated file): nothing to compare
    for topic, schema in EXPECTED_TOPICS.items():
        if topic not in check.topics:
            if topic not in OPTIONAL_TOPICS:
                check.policy.append(f"channel {topic} ({schema}) is missing")
        elif check.topics[topic] != schema:
            check.policy.append(
                f"channel {topic} has schema {check.topics[topic]!r}, expected {schema!r}"
            )
    extra = sorted(set(check.topics) - set(EXPECTED_TOPICS))
    if extra:
        check.policy.append(f"unexpected channels {extra}")
    return check


def _check_session_mcap(buf: Buffer, rel: str, sid: str | None, res: _Result) -> None:
    check = check_session_mcap(buf, rel)
    res.problems += check.findings  # damage, and policy: a phri-data session file meets both
    res.facts["joint_states"] = check.message_counts.get("/joint_states")
    res.facts["feedback"] = feedback_message_counts(check.message_counts)
    res.facts["recovered"] = lost_data(check.metadata)  # rebuilt, and some data was lost
    if not check.has_summary:
        return
    session = check.metadata.get("session")
    if session is None:
        res.problems.append("no 'session' Metadata record")
    elif sid is not None and session.get("session_id") != sid:
        res.problems.append(f"Metadata session_id {session.get('session_id')!r} is not {sid!r}")
    elif "format_version" in session:
        try:
            check_format_version(session["format_version"], "Metadata 'session'")
        except DatasetError as err:
            res.problems.append(str(err))
    if "config.json" not in check.attachments:
        res.problems.append("no config.json attachment")


def _cross_checks(manifest: Manifest, facts: dict[str, dict[str, Any]]) -> list[Problem]:
    out: list[Problem] = []
    sessions = list(manifest.sessions)
    for sid in sessions:
        for rel in (mcap_rel(sid), steps_rel(sid)):
            if rel not in manifest.files:
                out.append(Problem(MANIFEST_NAME, f"session {sid!r}: {rel} is not listed"))
    tables = {name: facts.get(rel, {}).get("table") for name, rel in ROW_TABLES.items()}
    for rel in ROW_TABLES.values():
        if rel not in manifest.files:
            out.append(Problem(MANIFEST_NAME, f"{rel} is not listed"))
    rows: dict[str, dict[str, Any]] = {}
    sessions_table = tables["sessions"]
    if sessions_table is not None:
        out += [
            Problem(ROW_TABLES["sessions"], p) for p in check_sessions(sessions_table, sessions)
        ]
        rows = {r["session_id"]: r for r in sessions_table.to_pylist()}
    for sid in sessions:
        row = rows.get(sid, {})
        n_steps = row.get("n_steps")
        steps = facts.get(steps_rel(sid), {}).get("table")
        joint_states = facts.get(mcap_rel(sid), {}).get("joint_states")
        if steps is not None and n_steps is not None and steps.num_rows != n_steps:
            out.append(
                Problem(
                    steps_rel(sid), f"{steps.num_rows} rows, sessions.parquet n_steps={n_steps}"
                )
            )
        if steps is not None and joint_states is not None and joint_states != steps.num_rows:
            out.append(
                Problem(
                    mcap_rel(sid),
                    f"{joint_states} /joint_states messages, the steps table {steps.num_rows} rows",
                )
            )
    if tables["corrections"] is not None:
        counts = {sid: rows.get(sid, {}).get("n_corrections") for sid in sessions}
        out += [
            Problem(ROW_TABLES["corrections"], p)
            for p in check_corrections(tables["corrections"], counts)
        ]
    if tables["plans"] is not None:
        out += [Problem(ROW_TABLES["plans"], p) for p in check_plans(tables["plans"], sessions)]
    found = feedback_cross_checks(manifest.sessions, manifest.files, facts)
    return out + [Problem(rel, message) for rel, message in found]
