"""`import_study`: a study log folder -> a phri-data dataset (`phri import`).

Steps, in this order:

1. find the sessions from the file names (`StudyImporter.find_sessions`), keep those matching
   ``only`` (glob patterns on session ids);
2. read and check every kept session (`StudyImporter.read_session`). A bad file (missing,
   truncated, a non-numeric cell, a file name that does not parse) stops the import *before
   anything is written*, with a `StudyLogError` naming the file and line; with
   ``skip_invalid`` the session is reported and left out (an unparseable file name cannot be
   attributed to a session: it is reported and its file left out);
3. prepare the output folder (`phri_data.recorders.record.prepare_output_dir`: new or empty,
   or with ``overwrite`` a previous dataset) and write an empty manifest, so that an
   interrupted import leaves a dataset that lists no session and can be overwritten;
4. per session (on an executor, in chunks of one task; results kept in session-id order):
   build its records and metrics
   (`phri_data.importers.session`), write ``sessions/<id>.mcap`` (temporary name,
   renamed when complete) and ``tables/steps/<id>.parquet`` (atomic);
5. write ``tables/{sessions,corrections,plans}.parquet`` and ``dataset.json`` (atomic).

Determinism: no wall clock and no absolute path is written (the manifest's generator names the
importer, the folder's name and the options; the metadata names files relative to the study
folder, with their sha256), so the same folder gives byte-identical datasets wherever it lies.
"""

from __future__ import annotations

import fnmatch
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from phri_data.errors import ConfigError
from phri_data.executors import make_executor
from phri_data.faults import Faults
from phri_data.importers import IMPORTERS, StudyImporter
from phri_data.importers.base import StudySession
from phri_data.importers.csvlog import StudyLogError
from phri_data.importers.session import (
    build_session,
    check_session,
    session_rows,
    write_session,
)
from phri_data.importers.task_model import TaskModel
from phri_data.provenance import current_provenance
from phri_data.recorders.record import prepare_output_dir
from phri_data.robot.kinematics import ArmKinematics
from phri_data.store.dataset_tables import write_dataset_tables
from phri_data.store.manifest import sha256_file, write_manifest

ProgressCallback = Callable[[int, int], None]


@dataclass
class ImportResult:
    """What an import wrote: session ids and sessions.parquet rows (in order), sessions left
    out as invalid ({session id or file: reason}) and files ignored (not part of the format)."""

    out_dir: Path
    importer: str
    session_ids: list[str] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)
    skipped: dict[str, str] = field(default_factory=dict)
    ignored: list[str] = field(default_factory=list)


def import_study(
    importer: str | StudyImporter,
    folder: str | Path,
    out_dir: str | Path,
    *,
    skip_invalid: bool = False,
    overwrite: bool = False,
    only: Sequence[str] = (),
    name: str | None = None,
    progress: ProgressCallback | None = None,
    jobs: int = 1,
    executor: str = "process",
    faults: Faults | None = None,
) -> ImportResult:
    """Import the study folder `folder` into the dataset `out_dir` (see the module docstring).

    progress(done, total) is called with the number of sessions written. Step 4 runs on
    `executor` (`phri_data.executors`) in up to `jobs` chunks per task; the dataset
    is byte-identical for any `jobs` and executor. ``faults``: crash-test stages
    (`phri_data.faults`; default: from ``PHRI_FAULT``).
    """
    make_executor(executor, jobs)  # unknown executor or bad jobs: fail before reading
    faults = Faults.from_env() if faults is None else faults
    imp = IMPORTERS.get(importer)() if isinstance(importer, str) else importer
    src, out = Path(folder), Path(out_dir)
    found = imp.find_sessions(src)
    entries = [e for e in found.sessions if _matches(e.session_id, only)]
    if only and not entries:
        raise ConfigError(
            f"--only {','.join(only)}: matches none of the {len(found.sessions)} sessions in {src}"
        )
    result = ImportResult(out_dir=out, importer=imp.name, ignored=list(found.ignored))
    for problem in found.problems:
        if not skip_invalid:
            raise StudyLogError(problem)
        result.skipped[problem.split(": ", 1)[0]] = problem
    sessions: list[StudySession] = []
    for entry in entries:
        try:
            session = imp.read_session(src, entry)
            check_session(session)
        except StudyLogError as err:
            if not skip_invalid:
                raise
            result.skipped[entry.session_id] = str(err)
            continue
        sessions.append(session)
    if not sessions:
        raise StudyLogError(f"{src}: no valid session to import")
    prepare_output_dir(out, overwrite)
    generator = {
        "import": {
            "importer": imp.name,
            "study": imp.study,
            "folder": src.resolve().name,
            "only": list(only),
            "skip_invalid": skip_invalid,
            "skipped": dict(sorted(result.skipped.items())),
            "ignored": result.ignored,
        }
    }
    dataset_name = name or out.name
    provenance = current_provenance()
    write_manifest(
        out,
        name=dataset_name,
        generator=generator,
        sessions=[],
        files={},
        provenance=provenance,
        faults=faults,
    )
    files: dict[str, str] = {}
    corrections: list[dict[str, Any]] = []
    plans: list[dict[str, Any]] = []
    if progress:
        progress(0, len(sessions))
    runner = make_executor(executor, jobs)
    chunks = _chunks(sessions, jobs, imp, src, out, faults)
    done = 0
    written: list[_Written] = []
    for chunk_result in runner.map_ordered(import_chunk, chunks):
        written += chunk_result
        done += len(chunk_result)
        if progress:
            progress(done, len(sessions))
    for w in sorted(written, key=lambda w: w.index):
        files.update(w.files)
        corrections += w.corrections
        plans += w.plans
        result.rows.append(w.summary)
        result.session_ids.append(w.session_id)
    for rel in write_dataset_tables(out, result.rows, corrections, plans, faults):
        files[rel] = sha256_file(out / rel)
    write_manifest(
        out,
        name=dataset_name,
        generator=generator,
        sessions=result.session_ids,
        files=files,
        provenance=provenance,
        faults=faults,
    )
    return result


@dataclass(frozen=True)
class _Chunk:
    """One executor task: consecutive sessions of one task, with their import indices."""

    importer: StudyImporter
    src: Path
    out: Path
    task: str
    sessions: tuple[tuple[int, StudySession], ...]
    faults: Faults


@dataclass(frozen=True)
class _Written:
    index: int
    session_id: str
    files: dict[str, str]
    corrections: list[dict[str, Any]]
    plans: list[dict[str, Any]]
    summary: dict[str, Any]


def _chunks(
    sessions: Sequence[StudySession],
    jobs: int,
    imp: StudyImporter,
    src: Path,
    out: Path,
    faults: Faults,
) -> list[_Chunk]:
    """Per task (first-appearance order), its sessions in at most `jobs` contiguous chunks: a
    chunk builds its task model (reference plans, memoized final plans) once."""
    by_task: dict[str, list[tuple[int, StudySession]]] = {}
    for i, session in enumerate(sessions):
        by_task.setdefault(session.task, []).append((i, session))
    chunks = []
    for task, items in by_task.items():
        n = min(jobs, len(items))
        for k in range(n):
            part = items[k * len(items) // n : (k + 1) * len(items) // n]
            chunks.append(_Chunk(imp, src, out, task, tuple(part), faults))
    return chunks


def import_chunk(chunk: _Chunk) -> list[_Written]:
    """Build and write every session of `chunk` (`sessions/<id>.mcap` and its steps table)."""
    kin = ArmKinematics()
    model = TaskModel.build(chunk.task, kin)
    written = []
    for i, session in chunk.sessions:
        built = build_session(session, chunk.importer, model, i, chunk.src)
        files = write_session(built, chunk.out, kin, chunk.faults)
        rows_c, rows_p = session_rows(built)
        written.append(_Written(i, built.session_id, files, rows_c, rows_p, built.summary))
    return written


def _matches(session_id: str, patterns: Sequence[str]) -> bool:
    return not patterns or any(fnmatch.fnmatchcase(session_id, p) for p in patterns)
