"""`phri dataset repair`: fix what can be fixed, from the MCAPs (the source of truth).

In order:

1. Leftover temporary files of interrupted writes are moved into the backup folder.
2. Session MCAPs (``sessions/*.mcap``) that fail `check_session_mcap` (truncated by a crash, a
   corrupt chunk, chunk times or message indexes that disagree with the messages) are rebuilt by
   `recover_mcap` into valid indexed files holding every readable message (an unlisted one
   holding no readable message at all, e.g. 0 bytes, is moved to the backup). A file rebuilt
   without loss (every message read and verified) stays complete; one that lost data never
   counts as a complete session: a crashed recording stays out of ``dataset.json`` (its
   recovered MCAP stays readable in ``sessions/``), while a listed session keeps its (intact)
   tables.
3. The session set: the manifest's sessions, plus every unlisted intact MCAP that ends with a
   ``session_end`` event (a recorder killed after a session finished but before it was listed;
   left out again in step 5 when its rows cannot be regenerated, e.g. an imported session).
4. Steps tables that are missing, unreadable, invalid (NaN, wrong rows, ...), changed since the
   manifest, or out of step with their MCAP are regenerated from the MCAP.
5. ``sessions``, ``corrections`` and ``plans`` tables: a missing, unreadable or changed table is
   rebuilt for every session; otherwise only the sessions whose rows are invalid or missing are
   (`regenerate.session_rows`; the other rows are kept as they are).
6. The manifest (``tables/files.parquet`` and ``dataset.json``) is rewritten in this package's
   layout (a format 1.x dataset is migrated: its lists move into the file table): re-hashed
   entries for the files repair wrote or validated,
   the old entry for a file it could not fix (so `verify` keeps reporting it), no entry for an
   unsafe path (``..``, absolute) or a recovered incomplete session. ``provenance`` is kept as
   read (the MCAPs, computed by those versions, are the source of truth; a 1.0 manifest stays
   without); with no readable ``dataset.json`` it is the running install's.

Nothing is deleted: every replaced or moved file is kept under ``DIR/.repair-backup/<n>/``
(`repair_files.Backup`). A newer major format version is refused (nothing is touched). What
could not be fixed is returned as problems (`RepairReport.unfixed`).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from phri_data.datasets.integrity.checks import BACKUP_DIR, mcap_rel, session_of, steps_rel
from phri_data.datasets.integrity.manifest_check import lenient_manifest
from phri_data.datasets.integrity.regenerate import steps_table_of
from phri_data.datasets.integrity.repair_files import Backup, RepairState
from phri_data.datasets.integrity.repair_tables import repair_tables
from phri_data.datasets.integrity.verify import Problem, check_session_mcap
from phri_data.datasets.integrity.verify_feedback import feedback_message_counts
from phri_data.datasets.integrity.verify_tables import check_steps
from phri_data.errors import DatasetError
from phri_data.faults import Faults, Stage
from phri_data.provenance import current_provenance
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.atomic import is_temporary, temporary_path
from phri_data.store.file_table import FileEntry
from phri_data.store.manifest import (
    CREATED_BY,
    Manifest,
    commit_manifest,
    read_manifest,
    scan_files,
    sha256_file,
)
from phri_data.store.mcapfile.recovery import lost_data, recover_mcap
from phri_data.store.paths import FILE_TABLE, MANIFEST_NAME
from phri_data.store.tables import write_parquet

ProgressCallback = Callable[[int, int], None]


@dataclass
class RepairReport:
    """What repair did (``actions``: file, what) and what it could not fix."""

    root: Path
    actions: list[tuple[str, str]] = field(default_factory=list)
    unfixed: list[Problem] = field(default_factory=list)
    backup: Path | None = None


def repair_dataset(
    root: str | os.PathLike[str],
    progress: ProgressCallback | None = None,
    faults: Faults | None = None,
) -> RepairReport:
    """Repair the dataset at ``root`` (see the module docstring). ``faults``: crash-test
    stages (`phri_data.faults`; default: from ``PHRI_FAULT``)."""
    faults = Faults.from_env() if faults is None else faults
    base = Path(root)
    if not base.is_dir():
        raise DatasetError(f"{base}: not a directory")
    mc = lenient_manifest(base)
    if mc.fatal:
        raise DatasetError(f"{base / MANIFEST_NAME}: {mc.problems[0]}; repair leaves it as it is")
    if not mc.exists and not ((base / "sessions").is_dir() or (base / "tables").is_dir()):
        raise DatasetError(f"{base}: not a phri-data dataset (no {MANIFEST_NAME})")
    manifest = mc.manifest or Manifest(  # no dataset.json: every table listed is repair's
        name=base.name, generator={}, sessions=(), files={}, provenance=current_provenance()
    )
    state = RepairState(root=base, manifest=manifest, backup=Backup(base, faults=faults))
    if mc.exists:
        for problem in mc.problems:
            state.backup.note(MANIFEST_NAME, f"entry dropped: {problem}")
    steps: list[Callable[[RepairState], None]] = [
        _move_temporaries,
        _fix_mcaps,
        _choose_sessions,
        _fix_steps,
        repair_tables,
        _write_manifest,
    ]
    for i, step in enumerate(steps):
        if progress:
            progress(i, len(steps))
        step(state)
    if progress:
        progress(len(steps), len(steps))
    return RepairReport(
        root=base,
        actions=state.backup.actions,
        unfixed=sorted(state.unfixed),
        backup=state.backup.folder if state.backup.used else None,
    )


def _move_temporaries(s: RepairState) -> None:
    for p in sorted(s.root.rglob("*")):
        if p.is_file() and is_temporary(p) and BACKUP_DIR not in p.relative_to(s.root).parts:
            s.backup.move(p.relative_to(s.root).as_posix(), "leftover of an interrupted write")


def _fix_mcaps(s: RepairState) -> None:
    listed = {rel for rel in s.manifest.files if rel.endswith(".mcap")}
    on_disk = {rel for rel in scan_files(s.root) if rel.endswith(".mcap")}
    for rel in sorted(listed | on_disk):
        sid = session_of(rel)
        if sid is None:
            continue
        path = s.root / rel
        s.complete[sid] = False
        if not path.is_file():
            s.unfixed.append(Problem(rel, "listed but missing; nothing to rebuild it from"))
            continue
        check = check_session_mcap(path.read_bytes(), rel)
        if check.ok:
            s.complete[sid] = not lost_data(check.metadata)
            s.feedback_messages[sid] = feedback_message_counts(check.message_counts)
            entry = s.manifest.files.get(rel)
            if entry is not None and sha256_file(path) != entry.sha256:
                s.changed_mcaps.add(sid)
            s.validated.add(rel)
            continue
        work = temporary_path(path)
        try:
            rep = recover_mcap(path, work)
        except DatasetError as err:
            damage = check.findings[0].split(";")[0]
            if rel in listed:
                s.unfixed.append(Problem(rel, f"{damage}; cannot recover: {err}"))
            else:  # e.g. a recorder killed right after creating the file
                s.backup.move(rel, "unlisted and holds no readable message")
            continue
        lost = f", {rep.chunks_corrupt} corrupt chunks skipped" if rep.chunks_corrupt else ""
        damage = check.findings[0].split(";")[0]
        s.backup.install(
            rel,
            work,
            f"rebuilt from the damaged file ({damage}): {rep.messages} messages "
            f"in {rep.chunks_recovered} chunks{lost}",
        )
        s.validated.add(rel)
        s.complete[sid] = rep.lossless  # e.g. only its chunk times or indexes were wrong


def _choose_sessions(s: RepairState) -> None:
    """The manifest's sessions, then unlisted intact MCAPs of complete sessions (sorted)."""
    s.sessions = list(s.manifest.sessions)
    for sid in sorted(sid for sid, ok in s.complete.items() if ok and sid not in s.sessions):
        try:
            decoded = s.decode(sid)
        except DatasetError as err:
            s.unfixed.append(Problem(mcap_rel(sid), f"cannot be decoded: {err}"))
            continue
        if decoded.complete and decoded.session_id == sid:
            s.sessions.append(sid)
            s.added.add(sid)
            s.backup.note(mcap_rel(sid), "a complete session dataset.json did not list: added")


def _fix_steps(s: RepairState) -> None:
    for sid in s.sessions:
        rel = steps_rel(sid)
        why = _steps_problem(s, sid, rel)
        if why is None:
            s.validated.add(rel)
            continue
        if not s.complete.get(sid):
            s.unfixed.append(Problem(rel, f"{why}; its MCAP is incomplete or missing"))
            continue
        try:
            table = steps_table_of(s.decode(sid))
        except DatasetError as err:
            s.unfixed.append(Problem(rel, f"{why}; cannot regenerate: {err}"))
            continue
        s.backup.replace(rel, partial(write_parquet, table=table), f"regenerated from MCAP ({why})")
        s.validated.add(rel)


def _steps_problem(s: RepairState, sid: str, rel: str) -> str | None:
    path = s.root / rel
    if not path.is_file():
        return "missing"
    try:
        table = pq.read_table(path)
    except (pa.ArrowException, OSError) as err:
        return f"unreadable ({path.stat().st_size} bytes): {' '.join(str(err).split())}"
    problems = check_steps(table, sid)
    if problems:
        return problems[0]
    entry = s.manifest.files.get(rel)
    if entry is not None and sha256_file(path) != entry.sha256:
        return "changed since dataset.json was written"
    if sid in s.changed_mcaps:
        return "its MCAP changed since dataset.json was written"
    if s.complete.get(sid) and table.num_rows != len(s.decode(sid).steps):
        return f"{table.num_rows} rows, the MCAP holds {len(s.decode(sid).steps)} samples"
    return None


def _write_manifest(s: RepairState) -> None:
    old, listed = s.manifest, set(s.sessions)
    files: dict[str, FileEntry] = {}
    for rel in sorted(set(old.files) | s.validated):
        path, sid = s.root / rel, session_of(rel)
        if sid is not None and sid not in listed and rel not in old.files:
            continue  # e.g. the recovered MCAP of a crashed, incomplete recording
        if rel in s.validated and path.is_file():
            files[rel] = FileEntry(sha256=sha256_file(path), bytes=path.stat().st_size)
        elif rel in old.files:
            files[rel] = old.files[rel]  # not fixed: verify keeps reporting it
    new = Manifest(
        name=old.name or s.root.name,
        generator=old.generator,
        sessions=tuple(s.sessions),
        files=files,
        format_version=_newer(old.format_version, FORMAT_VERSION),
        created_by=old.created_by or CREATED_BY,
        extra=old.extra,
        provenance=old.provenance,
    )
    if _unchanged(s.root, new):
        return
    path = s.root / MANIFEST_NAME
    s.backup.faults.reach(Stage.BEFORE_MANIFEST, path)
    for rel in (FILE_TABLE, MANIFEST_NAME):
        if (s.root / rel).is_file():
            s.backup.keep(rel)
    commit_manifest(s.root, new, s.backup.faults)
    what = f"migrated from format {old.format_version}: " if old.legacy else "rewritten: "
    s.backup.note(MANIFEST_NAME, f"{what}{len(s.sessions)} sessions, {len(files)} files")


def _unchanged(root: Path, new: Manifest) -> bool:
    """True when the manifest on disk reads back (strictly, in this layout) as ``new``."""
    try:
        now = read_manifest(root)
    except DatasetError:
        return False
    same = (now.sessions, dict(now.files), now.head({})) == (new.sessions, new.files, new.head({}))
    return not now.legacy and same


def _newer(a: str, b: str) -> str:
    """The later of two semver strings of the same major (else ``b``, this package's)."""
    try:
        va, vb = (tuple(int(x) for x in v.split(".")) for v in (a, b))
    except ValueError:
        return b
    return a if va[0] == vb[0] and va > vb else b
