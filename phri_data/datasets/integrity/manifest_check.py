"""Read a possibly damaged manifest entry by entry (for `verify` and `repair`).

`read_manifest` (the readers' path) refuses a manifest at its first bad field. `lenient_manifest`
instead reports every bad field (of ``dataset.json``, and row by row of the file table
``tables/files.parquet``) and keeps what is valid, so that verify can list all problems and
repair can rebuild around them; a file table whose checksum differs from the head (a crash
between the two writes) is still read, the difference reported. A format 1.x manifest is read
from its JSON lists. A manifest of another major ``format_version`` is *fatal*: its layout
cannot be interpreted, so nothing else is reported or touched.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from phri_data.errors import DatasetError
from phri_data.provenance import FIELD as PROVENANCE
from phri_data.provenance import provenance_problem
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.file_table import FileEntry, parquet_file_table, parse_file_table
from phri_data.store.manifest import (
    HEAD_KEYS,
    LEGACY_KEYS,
    LEGACY_MAJOR,
    Manifest,
    check_format_version,
    major_of,
)
from phri_data.store.paths import FILE_TABLE, MANIFEST_NAME, check_relative_path, dataset_path
from phri_data.store.tables import check_session_id

_SHA256: Final = re.compile(r"^[0-9a-f]{64}$")


@dataclass
class ManifestCheck:
    """What `lenient_manifest` read: the valid part (None if there is none) and the problems."""

    manifest: Manifest | None
    problems: list[str] = field(default_factory=list)
    fatal: bool = False
    """The format version is of another major: nothing else can be interpreted."""
    exists: bool = True


def lenient_manifest(dataset_dir: str | os.PathLike[str]) -> ManifestCheck:
    """Parse ``dataset.json`` keeping every valid entry (see module docstring)."""
    path = Path(dataset_dir) / MANIFEST_NAME
    if not path.is_file():
        return ManifestCheck(None, ["missing"], exists=False)
    try:
        obj = json.loads(path.read_bytes())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError) as err:
        return ManifestCheck(None, [f"unreadable or not JSON: {type(err).__name__}: {err}"])
    if not isinstance(obj, dict):
        return ManifestCheck(None, [f"top level is a {type(obj).__name__}, not an object"])
    problems: list[str] = []
    version = obj.get("format_version")
    if not isinstance(version, str):
        problems.append(f"format_version {version!r} is missing or not a string")
        version = FORMAT_VERSION
    else:
        try:
            check_format_version(version, "format_version")
        except DatasetError as err:
            message = str(err).removeprefix("format_version: ")
            if "major version" in message:
                return ManifestCheck(None, [message], fatal=True)
            problems.append(message)
            version = FORMAT_VERSION
    legacy = major_of(version) == LEGACY_MAJOR
    files: Mapping[str, FileEntry]
    if legacy:
        files = _files(obj.get("files"), problems)
        sessions = _sessions(obj.get("sessions"), problems)
    else:
        files, sessions = _file_table(Path(dataset_dir), obj, problems)
    name = _typed(obj, "name", str, "", problems)
    created_by = _typed(obj, "created_by", str, "", problems)
    generator = _typed(obj, "generator", dict, {}, problems)
    provenance = obj.get(PROVENANCE)
    why = None if provenance is None else provenance_problem(provenance)
    if why:
        problems.append(f"field {PROVENANCE!r} {why} (dropped)")
        provenance = None
    manifest = Manifest(
        name=name,
        generator=generator,
        sessions=tuple(sessions),
        files=files,
        format_version=version,
        created_by=created_by,
        extra={k: v for k, v in obj.items() if k not in (LEGACY_KEYS if legacy else HEAD_KEYS)},
        provenance=provenance,
    )
    return ManifestCheck(manifest, problems)


def _file_table(
    root: Path, obj: dict[str, Any], problems: list[str]
) -> tuple[Mapping[str, FileEntry], list[str]]:
    """The valid rows of the file table ``obj`` names (none when it cannot be read)."""
    ref = obj.get("file_table")
    if not isinstance(ref, dict):
        problems.append(f"field 'file_table' must be an object, got {ref!r:.60}")
        return {}, []
    rel, sha, size = ref.get("path"), ref.get("sha256"), ref.get("bytes")
    try:
        path = dataset_path(root, rel if isinstance(rel, str) else FILE_TABLE, "file_table")
        data = path.read_bytes()
        table = parquet_file_table(data, Path(path.relative_to(root)))
    except (DatasetError, OSError) as err:
        problems.append(f"file table {rel!r:.60}: {err}")
        return {}, []
    if size != len(data) or sha != hashlib.sha256(data).hexdigest():
        problems.append(
            f"{rel}: {len(data)} bytes and a sha256 that differ from file_table "
            f"({size!r:.20} bytes): an interrupted write or a changed file"
        )
    ft, ids, bad = parse_file_table(table)
    sessions = ids.to_pylist()
    problems += [f"{rel}: {p}" for p in bad]
    for key, count in (("session_count", len(sessions)), ("file_count", len(ft))):
        if obj.get(key) != count:
            problems.append(f"field {key!r} = {obj.get(key)!r:.20}, the file table lists {count}")
    return ft, list(sessions)


def _files(value: Any, problems: list[str]) -> dict[str, FileEntry]:
    if not isinstance(value, dict):
        problems.append(f"field 'files' must be an object, got {value!r:.60}")
        return {}
    out = {}
    for rel, entry in value.items():
        try:
            check_relative_path(rel, "files")
        except DatasetError as err:
            problems.append(f"{str(err).removeprefix('files: ')} (entry ignored)")
            continue
        sha = entry.get("sha256") if isinstance(entry, dict) else None
        size = entry.get("bytes") if isinstance(entry, dict) else None
        if not isinstance(sha, str) or not _SHA256.match(sha):
            problems.append(f"files[{rel!r}].sha256 = {sha!r:.70} is not 64 hex digits")
            continue
        if not isinstance(size, int) or isinstance(size, bool) or size < 0:
            problems.append(f"files[{rel!r}].bytes = {size!r:.40} is not a size")
            continue
        out[rel] = FileEntry(sha256=sha, bytes=size)
    return out


def _sessions(value: Any, problems: list[str]) -> list[str]:
    if not isinstance(value, list):
        problems.append(f"field 'sessions' must be a list, got {value!r:.60}")
        return []
    out: list[str] = []
    seen: set[str] = set()
    for sid in value:
        try:
            if not isinstance(sid, str):
                raise DatasetError(f"session id {sid!r:.60} is not a string")
            check_session_id(sid)
        except DatasetError as err:
            problems.append(f"sessions: {err}")
            continue
        if sid in seen:
            problems.append(f"sessions: duplicate session id {sid!r}")
            continue
        seen.add(sid)
        out.append(sid)
    return out


def _typed(obj: dict[str, Any], key: str, kind: type, default: Any, problems: list[str]) -> Any:
    value = obj.get(key, default)
    if not isinstance(value, kind):
        problems.append(f"field {key!r} must be a {kind.__name__}, got {value!r:.60}")
        return default
    return value
