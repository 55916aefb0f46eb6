"""`phri dataset merge` and `phri dataset split`: new datasets from existing ones.

Session ids stay unique. **Collisions are refused, never renamed**: a session id is written
into its MCAP (Metadata and config attachment), its steps table and its config, so renaming it
would rewrite the source-of-truth files. The one exception is a session that is *identical* in
both inputs (same MCAP and steps sha256 and the same sessions row, e.g. the same recording
copied into two datasets): it is kept once. Recorded session ids already carry task, learner,
human model, seed and index (``cup-map-rational-s0-0003``), so datasets recorded with different
seeds never collide.

``split --by task|learner|participant`` writes one dataset per value into ``OUTDIR/<value>/``.
A *participant* is the ``participant`` column (format 1.3.0: the study participant of an import,
the sampled person of a simulation; sessions recorded with the same seed and index meet the same
participant whatever the learner, so a paired none/map design stays together). Sessions tables
of older formats lack it: a simulated session's participant then follows from its config
(`simulated_participant`), any other's is ``<human>-<8 hex digits of sha256(human_params_json)>``.
Sessions without a participant (the reference demonstrations of an import) group under their
``human`` (``reference``).

Both write through `subset.write_subset` (every byte copied is checked against its manifest
checksum; the output appears only when complete; the inputs are only read) and recompute the
manifest, the file checksums and the tables of the new dataset (its `phri dataset info`
statistics follow from them). Extra top-level manifest keys of newer minor versions are not
carried over; the output has this package's ``format_version``. ``provenance``
(`phri_data.provenance`): split keeps the source's; merge records the inputs' when they agree
and the list of their distinct entries otherwise, and returns a one-line warning.
"""

from __future__ import annotations

import hashlib
import os
import re
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from phri_data.datasets.integrity.checks import mcap_rel, steps_rel
from phri_data.datasets.reader import Dataset, open_intact, parse_session_config
from phri_data.datasets.subset import Part, ProgressCallback, check_output_dir, write_subset
from phri_data.errors import ConfigError, DatasetError
from phri_data.faults import Faults, Stage
from phri_data.provenance import combine, version_difference
from phri_data.recorders.config import simulated_participant
from phri_data.store.atomic import fsync_dir, temporary_path

SPLIT_KEYS: Final = ("task", "learner", "participant")
_SAFE: Final = re.compile(r"[^A-Za-z0-9_.-]")


@dataclass(frozen=True)
class SubsetResult:
    """One dataset written: where, how many sessions, and notes (e.g. deduplicated ids)."""

    path: Path
    sessions: int
    notes: tuple[str, ...] = ()
    warning: str | None = None
    """merge: how the inputs' package versions differ (`provenance.version_difference`)."""


def merge_datasets(
    inputs: Sequence[str | os.PathLike[str]],
    out: str | os.PathLike[str],
    progress: ProgressCallback | None = None,
    faults: Faults | None = None,
) -> SubsetResult:
    """Merge the datasets ``inputs`` (in order) into the new dataset ``out``. ``faults``:
    crash-test stages (`phri_data.faults`; default: from ``PHRI_FAULT``)."""
    faults = Faults.from_env() if faults is None else faults
    paths, target = [Path(p) for p in inputs], Path(out)
    if len(paths) < 2:
        raise ConfigError("merge needs at least two datasets")
    if len({p.resolve() for p in paths}) != len(paths):
        raise ConfigError("merge: the same dataset is given twice")
    check_output_dir(target, paths)
    checked = [open_intact(p) for p in paths]
    parts, notes, owner = [], [], {}
    clashes: list[str] = []
    rows = [_rows(ds) for ds in checked]
    for i, ds in enumerate(checked):
        keep = []
        for sid in ds.manifest.sessions:
            if sid not in owner:
                owner[sid] = i
                keep.append(sid)
            elif _identical(checked[owner[sid]], ds, sid, rows[owner[sid]], rows[i]):
                notes.append(f"session {sid} is identical in {paths[owner[sid]]} and {ds.path}")
            else:
                clashes.append(sid)
        parts.append(Part(ds, tuple(keep)))
    if clashes:
        raise DatasetError(
            f"merge: session ids in several inputs with different content: {clashes[:3]} "
            f"({len(clashes)} in all); session ids are never renamed, so merge refuses"
        )
    generator = {
        "merge": [
            {"name": ds.manifest.name, "generator": dict(ds.manifest.generator)} for ds in checked
        ]
    }
    versions = [ds.manifest.provenance for ds in checked]
    write_subset(
        parts,
        target,
        name=target.name,
        generator=generator,
        progress=progress,
        provenance=combine(versions),
        faults=faults,
    )
    warning = version_difference(versions, [str(p) for p in paths])
    return SubsetResult(target, sum(len(p.sessions) for p in parts), tuple(notes), warning)


def split_dataset(
    root: str | os.PathLike[str],
    by: str,
    out: str | os.PathLike[str],
    progress: ProgressCallback | None = None,
    faults: Faults | None = None,
) -> list[SubsetResult]:
    """Split the dataset at ``root`` into ``out/<value>/``, one dataset per value of ``by``.
    ``faults``: crash-test stages (`phri_data.faults`; default: from ``PHRI_FAULT``)."""
    faults = Faults.from_env() if faults is None else faults
    if by not in SPLIT_KEYS:
        raise ConfigError(f"--by {by!r}: must be one of {', '.join(SPLIT_KEYS)}")
    source, target = Path(root), Path(out)
    check_output_dir(target, [source])
    ds = open_intact(source)
    groups: dict[str, list[str]] = {}
    for row in ds.table.to_pylist():
        groups.setdefault(split_key(row, by), []).append(str(row["session_id"]))
    order = {sid: i for i, sid in enumerate(ds.manifest.sessions)}
    folders: dict[str, str] = {}
    for value in groups:
        folder = _SAFE.sub("_", value) or "_"
        if folder in folders.values() or folder.startswith("."):
            raise DatasetError(f"--by {by}: value {value!r} has no distinct folder name")
        folders[value] = folder
    tmp = temporary_path(target)
    if tmp.exists():
        raise DatasetError(f"{tmp}: a temporary folder of this name exists; remove it first")
    results = []
    try:
        tmp.mkdir(parents=True)
        for value, sids in sorted(groups.items()):
            sids.sort(key=order.__getitem__)
            generator = {
                "split": {
                    "source": ds.manifest.name,
                    "by": by,
                    "value": value,
                    "source_generator": dict(ds.manifest.generator),
                }
            }
            part = Part(ds, tuple(sids))
            name = f"{ds.manifest.name}-{by}-{folders[value]}"
            write_subset(
                [part],
                tmp / folders[value],
                name=name,
                generator=generator,
                provenance=ds.manifest.provenance,
                faults=faults,
            )
            results.append(SubsetResult(target / folders[value], len(sids)))
            if progress:
                progress(len(results), len(groups))
        fsync_dir(tmp)
        faults.reach(Stage.BEFORE_RENAME, target)
        if target.is_dir():
            target.rmdir()
        os.replace(tmp, target)
        faults.reach(Stage.AFTER_RENAME, target)
        fsync_dir(target.parent)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return results


def split_key(row: dict[str, Any], by: str) -> str:
    """The value of a sessions row that ``split --by`` groups on (module docstring)."""
    if by == "participant":
        if "participant" in row:  # format 1.3.0; null for a reference demonstration
            return str(row["participant"] or row.get("human") or "unknown")
        if row.get("config_json"):
            config = parse_session_config(
                row["config_json"], "sessions.parquet", str(row.get("session_id"))
            )
            return simulated_participant(config)
        params = str(row.get("human_params_json") or "")
        digest = hashlib.sha256(params.encode()).hexdigest()[:8]
        return f"{row.get('human') or 'unknown'}-{digest}"
    value = row.get(by)
    return "unknown" if value is None or value == "" else str(value)


def _rows(ds: Dataset) -> dict[str, dict[str, Any]]:
    return {str(r["session_id"]): r for r in ds.table.to_pylist()}


def _identical(
    a: Dataset, b: Dataset, sid: str, rows_a: dict[str, Any], rows_b: dict[str, Any]
) -> bool:
    for rel in (mcap_rel(sid), steps_rel(sid)):
        ea, eb = a.manifest.files.get(rel), b.manifest.files.get(rel)
        if ea is None or eb is None or ea.sha256 != eb.sha256:
            return False
    return bool(rows_a.get(sid) == rows_b.get(sid))
