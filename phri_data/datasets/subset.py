"""Write a new dataset from sessions of existing ones (what `merge` and `split` build on).

`write_subset` copies, for every chosen session, its MCAP and steps table (hashing every byte
while copying and refusing a file whose sha256 differs from its manifest), filters the
``sessions`` / ``corrections`` / ``plans`` tables and the feedback tables to the chosen sessions
(each read once and checked against its manifest checksum; a feedback table left without rows
is not written, as the recorder writes none), and writes a fresh ``dataset.json`` (sessions in the
given order, every file re-hashed, ``format_version`` of this package). Everything is written
into a temporary sibling folder that is renamed onto the output only when complete; on any error
it is removed, so a failed command leaves no partial dataset. Inputs are only read.
"""

from __future__ import annotations

import hashlib
import os
import shutil
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from phri_data.datasets.integrity.checks import (
    FEEDBACK_ROW_TABLES,
    ROW_TABLES,
    mcap_rel,
    steps_rel,
)
from phri_data.datasets.reader import Dataset
from phri_data.errors import ConfigError, DatasetError
from phri_data.faults import NO_FAULTS, Faults, Stage
from phri_data.store.atomic import fsync_dir, temporary_path
from phri_data.store.file_table import FileEntry
from phri_data.store.manifest import write_manifest
from phri_data.store.paths import MANIFEST_NAME
from phri_data.store.tables import write_parquet

ProgressCallback = Callable[[int, int], None]


@dataclass(frozen=True)
class Part:
    """Sessions (in order) taken from one checked dataset."""

    dataset: Dataset
    sessions: tuple[str, ...]


def check_output_dir(out: Path, inputs: Sequence[Path]) -> None:
    """Refuse an output that exists and is not an empty folder, or that overlaps an input."""
    if out.exists() and not (out.is_dir() and not any(out.iterdir())):
        raise ConfigError(f"--out {out}: exists and is not an empty directory")
    target = out.resolve()
    for src in inputs:
        s = src.resolve()
        if target == s or target.is_relative_to(s) or s.is_relative_to(target):
            raise ConfigError(f"--out {out}: overlaps the input dataset {src}")


def write_subset(
    parts: Sequence[Part],
    out: Path,
    *,
    name: str,
    generator: Mapping[str, Any],
    progress: ProgressCallback | None = None,
    provenance: Any = None,
    faults: Faults = NO_FAULTS,
) -> Path:
    """Write the dataset of ``parts`` at ``out`` (module docstring); returns ``out``.
    ``provenance``: its manifest field (`phri_data.provenance`); ``faults``: crash-test stages
    (`phri_data.faults`)."""
    tmp = temporary_path(out)
    if tmp.exists():
        raise DatasetError(f"{tmp}: a temporary folder of this name exists; remove it first")
    total = sum(len(p.sessions) for p in parts) * 2 + len(ROW_TABLES) + len(FEEDBACK_ROW_TABLES)
    done = 0
    try:
        (tmp / "sessions").mkdir(parents=True)
        (tmp / "tables" / "steps").mkdir(parents=True)
        files: dict[str, str] = {}
        for part in parts:
            for sid in part.sessions:
                for rel in (mcap_rel(sid), steps_rel(sid)):
                    entry = part.dataset.manifest.files.get(rel)
                    if entry is not None:
                        files[rel] = copy_verified(part.dataset.file(rel), tmp / rel, entry)
                        faults.reach(Stage.FILE_COPIED, tmp / rel)
                    done += 1
                    if progress:
                        progress(done, total)
        for rel in (*ROW_TABLES.values(), *FEEDBACK_ROW_TABLES.values()):
            table = _filtered_table(parts, rel)
            if table is not None and (table.num_rows or rel in ROW_TABLES.values()):
                write_parquet(tmp / rel, table, faults)
                files[rel] = _sha256(tmp / rel)
            done += 1
            if progress:
                progress(done, total)
        sessions = [sid for part in parts for sid in part.sessions]
        write_manifest(
            tmp,
            name=name,
            generator=generator,
            sessions=sessions,
            files=files,
            provenance=provenance,
            faults=faults,
        )
        fsync_dir(tmp)
        faults.reach(Stage.BEFORE_RENAME, out)
        if out.is_dir():
            out.rmdir()  # checked empty by check_output_dir
        os.replace(tmp, out)
        faults.reach(Stage.AFTER_RENAME, out)
        fsync_dir(out.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return out


def copy_verified(src: Path, dst: Path, entry: FileEntry) -> str:
    """Copy ``src`` to the new file ``dst`` hashing it; DatasetError (and no ``dst``) if its
    size or sha256 differs from ``entry``. Returns the sha256."""
    h = hashlib.sha256()
    size = 0
    try:
        with src.open("rb") as f, dst.open("xb") as g:
            while block := f.read(1 << 20):
                h.update(block)
                g.write(block)
                size += len(block)
            g.flush()
            os.fsync(g.fileno())
    except OSError as err:
        dst.unlink(missing_ok=True)
        raise DatasetError(f"{src}: cannot copy to {dst}: {err}") from err
    digest = h.hexdigest()
    if size != entry.bytes or digest != entry.sha256:
        dst.unlink(missing_ok=True)
        raise DatasetError(
            f"{src}: content differs from its {MANIFEST_NAME} checksum (run `phri dataset verify`)"
        )
    return digest


def verified_table(ds: Dataset, rel: str) -> pa.Table | None:
    """A listed table read once and checked against its manifest sha256 (None: not listed)."""
    entry = ds.manifest.files.get(rel)
    if entry is None:
        return None
    path = ds.file(rel)
    try:
        data = path.read_bytes()
    except OSError as err:
        raise DatasetError(f"{path}: cannot read: {err}") from err
    if len(data) != entry.bytes or hashlib.sha256(data).hexdigest() != entry.sha256:
        raise DatasetError(
            f"{path}: content differs from its {MANIFEST_NAME} checksum (run `phri dataset verify`)"
        )
    try:
        return pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError) as err:
        raise DatasetError(f"{path}: not a readable Parquet file: {err}") from err


def _filtered_table(parts: Sequence[Part], rel: str) -> pa.Table | None:
    pieces = []
    for part in parts:
        table = verified_table(part.dataset, rel)
        if table is None:
            continue
        if "session_id" not in table.column_names:
            raise DatasetError(f"{part.dataset.file(rel)}: no session_id column")
        keep = pc.is_in(table.column("session_id"), value_set=pa.array(part.sessions, pa.string()))
        pieces.append(table.filter(keep).replace_schema_metadata(None))
    if not pieces:
        return None
    try:
        return pa.concat_tables(pieces, promote_options="permissive")
    except (pa.ArrowException, TypeError) as err:
        raise DatasetError(f"{rel}: the inputs' tables do not share a schema: {err}") from err


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as f:
        while block := f.read(1 << 20):
            h.update(block)
    return h.hexdigest()
