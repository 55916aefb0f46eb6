"""The manifest of a dataset directory (docs/format.md): a small ``dataset.json`` head and the
file table ``tables/files.parquet``.

Head (JSON, sorted keys, indent 2, trailing newline, written atomically)::

    {"format_version": "2.0.0", "name": ..., "created_by": "phri-data <version>",
     "generator": {resolved generator config},
     "provenance": {"python": "3.11.7", "packages": {"mujoco": "4.1.0", ...}},
     "session_count": 2, "file_count": 7,
     "file_table": {"path": "tables/files.parquet", "sha256": "<64 hex>", "bytes": 1234}}

File table (`FILE_TABLE_SCHEMA`, Parquet): one row per listed session (``path`` null), in
session order, then one row per listed file sorted by path (``session_id``: the session the
file belongs to, `session_of`; null for a dataset-wide table). Its size does not enter the
head beyond its own checksum, so opening a dataset of 10^6 sessions reads a few kB of JSON and
a few Parquet columns, never a 300 MB JSON document (docs/scale.md).

Format 1.x (`LEGACY_MAJOR`) kept everything in ``dataset.json``: ``sessions`` (the id list)
and ``files`` (``{path: {"sha256", "bytes"}}``). Such a manifest is still read (the same
`Manifest`); every writer writes 2.x, and `phri dataset repair` migrates a 1.x dataset.

``provenance`` (optional: a 1.0 manifest has none) names the versions of the packages that
computed the numbers (`phri_data.provenance`).

Paths are relative POSIX paths (no absolute paths, no ``..``, no backslashes). Compatibility:
a manifest of this major version or of `LEGACY_MAJOR` is read (older or newer minor/patch:
minors only add optional content); another major version is refused with a DatasetError naming
both versions.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath
from typing import Any, Final

import pyarrow as pa

from phri_data import __version__
from phri_data.errors import DatasetError
from phri_data.faults import NO_FAULTS, Faults, Stage
from phri_data.provenance import FIELD as PROVENANCE
from phri_data.provenance import provenance_problem
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.atomic import atomic_write_bytes, is_temporary
from phri_data.store.file_table import (
    FILE_TABLE_SCHEMA,
    FileEntry,
    parquet_file_table,
    parse_file_table,
)
from phri_data.store.paths import (
    FILE_TABLE,
    MANIFEST_NAME,
    check_relative_path,
    dataset_path,
    session_of,
)
from phri_data.store.tables import write_parquet

LEGACY_MAJOR: Final = 1
"""Format major version whose ``dataset.json`` holds the session and file lists itself."""
CREATED_BY: Final = f"phri-data {__version__}"
HEAD_KEYS: Final = frozenset(
    {"format_version", "name", "created_by", "generator", PROVENANCE}
    | {"session_count", "file_count", "file_table"}
)
LEGACY_KEYS: Final = frozenset(
    {"format_version", "name", "created_by", "generator", PROVENANCE, "sessions", "files"}
)
_SEMVER: Final = re.compile(r"^(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)$")
_SHA256: Final = re.compile(r"^[0-9a-f]{64}$")


@dataclass(frozen=True)
class Manifest:
    """A parsed manifest (either layout); ``files`` maps relative POSIX paths to `FileEntry`."""

    name: str
    generator: Mapping[str, Any]
    sessions: tuple[str, ...]
    files: Mapping[str, FileEntry]
    format_version: str = FORMAT_VERSION
    created_by: str = CREATED_BY
    extra: Mapping[str, Any] = field(default_factory=dict)
    """Unknown top-level keys (from a newer minor version), kept as read."""
    provenance: Any = None
    """Package versions behind the numbers (`phri_data.provenance`); None: not recorded."""
    session_array: pa.Array | None = field(default=None, compare=False, repr=False)
    """``sessions`` as read from the file table (vectorised checks use it; None: not read)."""

    @property
    def session_ids(self) -> pa.Array:
        """``sessions`` as an Arrow string array."""
        if self.session_array is not None:
            return self.session_array
        return pa.array(self.sessions, pa.string())

    @property
    def legacy(self) -> bool:
        """True for a format 1.x manifest (lists inside ``dataset.json``; repair migrates)."""
        return major_of(self.format_version) == LEGACY_MAJOR

    def head(self, table: Mapping[str, Any]) -> dict[str, Any]:
        """The ``dataset.json`` object naming the file table ``table`` (path, sha256, bytes)."""
        recorded = {} if self.provenance is None else {PROVENANCE: self.provenance}
        return {
            **self.extra,
            **recorded,
            "format_version": self.format_version,
            "name": self.name,
            "created_by": self.created_by,
            "generator": dict(self.generator),
            "session_count": len(self.sessions),
            "file_count": len(self.files),
            "file_table": dict(table),
        }

    def file_table(self) -> pa.Table:
        """The file table (`FILE_TABLE_SCHEMA`): sessions in order, then files by path."""
        paths = sorted(self.files)
        entries = [self.files[p] for p in paths]
        n = len(self.sessions)
        return pa.table(
            {
                "session_id": [*self.sessions, *(session_of(p) for p in paths)],
                "path": [None] * n + paths,
                "bytes": [None] * n + [e.bytes for e in entries],
                "sha256": [None] * n + [bytes.fromhex(e.sha256) for e in entries],
            },
            schema=FILE_TABLE_SCHEMA,
        )


def major_of(version: str) -> int:
    """The major number of a semver string (-1 if it has none)."""
    m = _SEMVER.match(version)
    return -1 if m is None else int(m.group(1))


def sha256_file(path: str | os.PathLike[str], chunk_bytes: int = 1 << 20) -> str:
    """Hex SHA-256 of a file, read in ``chunk_bytes`` pieces."""
    h = hashlib.sha256()
    try:
        with open(path, "rb") as f:
            while block := f.read(chunk_bytes):
                h.update(block)
    except OSError as err:
        raise DatasetError(f"{path}: cannot read for checksum: {err}") from err
    return h.hexdigest()


def scan_files(dataset_dir: str | os.PathLike[str]) -> list[str]:
    """Relative POSIX paths of every regular file under the dataset, sorted; skips the
    manifest itself (``dataset.json`` and the file table), leftover temporary files of
    interrupted atomic writes and hidden folders (names starting with ".", e.g.
    ``.repair-backup/``)."""
    root = Path(dataset_dir)
    out = []
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        hidden = any(part.startswith(".") for part in PurePosixPath(rel).parts[:-1])
        own = rel in (MANIFEST_NAME, FILE_TABLE)
        if p.is_file() and not own and not is_temporary(p) and not hidden:
            out.append(rel)
    return out


def write_manifest(
    dataset_dir: str | os.PathLike[str],
    *,
    name: str,
    generator: Mapping[str, Any],
    sessions: Sequence[str],
    files: Iterable[str] | Mapping[str, str] | None = None,
    provenance: Any = None,
    faults: Faults = NO_FAULTS,
) -> Manifest:
    """Write the manifest (file table, then ``dataset.json``) listing ``files`` (default:
    `scan_files`) in this package's format; the one writer of every command (`commit_manifest`).

    ``files`` may map paths to sha256 hex digests already computed (e.g. by the worker that
    wrote the file); other files are hashed here. Sizes are always read from disk.
    ``provenance``: the package versions behind the numbers (writers pass
    `current_provenance` or what they inherit; None writes no field). ``faults``: the stages
    ``before-manifest``, ``file-table`` and ``after-manifest`` (`phri_data.faults`), and those
    of the atomic writes.
    """
    root = Path(dataset_dir)
    faults.reach(Stage.BEFORE_MANIFEST, root / MANIFEST_NAME)
    known = dict(files) if isinstance(files, Mapping) else {}
    rels = scan_files(root) if files is None else sorted(files)
    entries = {}
    for rel in rels:
        p = dataset_path(root, rel)
        if rel in (MANIFEST_NAME, FILE_TABLE) or not p.is_file():
            raise DatasetError(f"{p}: listed in the manifest but not a data file")
        sha = known.get(rel) or sha256_file(p)
        if not _SHA256.match(sha):
            raise DatasetError(f"{p}: sha256 {sha!r} is not 64 lowercase hex digits")
        entries[rel] = FileEntry(sha256=sha, bytes=p.stat().st_size)
    manifest = Manifest(
        name=name,
        generator=dict(generator),
        sessions=tuple(sessions),
        files=entries,
        provenance=provenance,
    )
    return commit_manifest(root, manifest, faults)


def commit_manifest(
    dataset_dir: str | os.PathLike[str], manifest: Manifest, faults: Faults = NO_FAULTS
) -> Manifest:
    """Write ``manifest``: ``tables/files.parquet`` atomically (stage ``file-table`` once it is
    in place), then ``dataset.json`` naming its sha256 and size (stage ``after-manifest``).
    A crash in between leaves the old ``dataset.json``, whose checksum no longer matches the
    table: readers refuse it in one line and `phri dataset repair` rewrites both."""
    root = Path(dataset_dir)
    where = root / MANIFEST_NAME
    why = None if manifest.provenance is None else provenance_problem(manifest.provenance)
    if why:
        raise DatasetError(f"{where}: provenance {why}")
    _check_sessions(list(manifest.sessions), where)
    try:
        head = manifest.head({"path": FILE_TABLE, "sha256": "0" * 64, "bytes": 0})
        json.dumps(head, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise DatasetError(f"{where}: generator config is not JSON: {err}") from err
    write_parquet(root / FILE_TABLE, manifest.file_table(), faults)
    faults.reach(Stage.FILE_TABLE, root / FILE_TABLE)
    table = root / FILE_TABLE
    head = manifest.head(
        {"path": FILE_TABLE, "sha256": sha256_file(table), "bytes": table.stat().st_size}
    )
    text = json.dumps(head, sort_keys=True, indent=2, allow_nan=False)
    atomic_write_bytes(where, (text + "\n").encode("utf-8"), faults)
    faults.reach(Stage.AFTER_MANIFEST, where)
    return manifest


def read_head(dataset_dir: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``dataset.json`` object, parsed but not checked; DatasetError naming the file."""
    path = Path(dataset_dir) / MANIFEST_NAME
    if not path.is_file():
        raise DatasetError(f"{path}: not found (is {dataset_dir} a phri-data dataset?)")
    try:
        obj = json.loads(path.read_bytes())
    except (OSError, UnicodeDecodeError, RecursionError) as err:
        raise DatasetError(f"{path}: unreadable: {type(err).__name__}: {err}") from err
    except json.JSONDecodeError as err:
        raise DatasetError(f"{path}: invalid JSON at line {err.lineno}: {err.msg}") from err
    if not isinstance(obj, dict):
        raise DatasetError(f"{path}: top level must be a JSON object, got {type(obj).__name__}")
    return obj


def read_manifest(dataset_dir: str | os.PathLike[str]) -> Manifest:
    """Read and validate the manifest (either layout); DatasetError naming the file and the
    bad field (of ``dataset.json`` or, by row, of the file table)."""
    root = Path(dataset_dir)
    path = root / MANIFEST_NAME
    obj = read_head(root)
    version = _field(obj, "format_version", str, path)
    check_format_version(version, str(path))
    files: Mapping[str, FileEntry]
    ids = None
    if major_of(version) == LEGACY_MAJOR:
        files = _legacy_files(_field(obj, "files", dict, path), path)
        sessions = _field(obj, "sessions", list, path)
        _check_sessions(sessions, path)
        known = LEGACY_KEYS
    else:
        ref = _field(obj, "file_table", dict, path)
        ft, ids, problems = parse_file_table(read_file_table(root, ref))
        if problems:
            raise DatasetError(f"{root / str(ref['path'])}: {problems[0]}")
        files, sessions = ft, ids.to_pylist()
        for key, count in (("session_count", len(sessions)), ("file_count", len(ft))):
            if _field(obj, key, int, path) != count:
                raise DatasetError(
                    f"{path}: field {key!r} = {obj[key]} but {FILE_TABLE} lists {count} "
                    "(run `phri dataset repair`)"
                )
        known = HEAD_KEYS
    provenance = obj.get(PROVENANCE)
    why = None if provenance is None else provenance_problem(provenance)
    if why:
        raise DatasetError(f"{path}: field {PROVENANCE!r} {why}")
    return Manifest(
        format_version=version,
        name=_field(obj, "name", str, path),
        created_by=_field(obj, "created_by", str, path),
        generator=_field(obj, "generator", dict, path),
        sessions=tuple(sessions),
        files=files,
        extra={k: v for k, v in obj.items() if k not in known},
        provenance=provenance,
        session_array=ids,
    )


def read_file_table(dataset_dir: str | os.PathLike[str], ref: Mapping[str, Any]) -> pa.Table:
    """The file table that ``dataset.json``'s ``file_table`` field (``ref``) names, checked
    against its size and sha256; DatasetError naming the file and what differs."""
    root = Path(dataset_dir)
    head = root / MANIFEST_NAME
    rel, sha, size = ref.get("path"), ref.get("sha256"), ref.get("bytes")
    if not isinstance(rel, str):
        raise DatasetError(f"{head}: file_table.path = {rel!r:.60} is not a path")
    if not isinstance(sha, str) or not _SHA256.match(sha):
        raise DatasetError(f"{head}: file_table.sha256 = {sha!r:.70} is not 64 hex digits")
    if not isinstance(size, int) or isinstance(size, bool) or size < 0:
        raise DatasetError(f"{head}: file_table.bytes = {size!r:.40} is not a size")
    path = dataset_path(root, rel, str(head))
    hint = "(an interrupted write or a damaged file: run `phri dataset repair`)"
    try:
        data = path.read_bytes()
    except OSError as err:
        raise DatasetError(f"{path}: named by {MANIFEST_NAME} but unreadable: {err}") from err
    if len(data) != size:
        raise DatasetError(f"{path}: {len(data)} bytes, {MANIFEST_NAME} says {size} {hint}")
    if hashlib.sha256(data).hexdigest() != sha:
        raise DatasetError(f"{path}: sha256 differs from {MANIFEST_NAME} {hint}")
    return parquet_file_table(data, path)


def _legacy_files(files_obj: dict[str, Any], path: Path) -> dict[str, FileEntry]:
    files = {}
    for rel, entry in files_obj.items():
        check_relative_path(rel, str(path))
        if not isinstance(entry, dict):
            raise DatasetError(f"{path}: files[{rel!r}] must be an object")
        sha, size = entry.get("sha256"), entry.get("bytes")
        if not isinstance(sha, str) or not _SHA256.match(sha):
            raise DatasetError(f"{path}: files[{rel!r}].sha256 = {sha!r} is not 64 hex digits")
        if not isinstance(size, int) or isinstance(size, bool) or size < 0:
            raise DatasetError(f"{path}: files[{rel!r}].bytes = {size!r} is not a size")
        files[rel] = FileEntry(sha256=sha, bytes=size)
    return files


def check_format_version(version: str, where: str = MANIFEST_NAME) -> None:
    """Accept ``version`` if it is semver with the major of `FORMAT_VERSION` or `LEGACY_MAJOR`."""
    m = _SEMVER.match(version)
    if m is None:
        raise DatasetError(f"{where}: format_version {version!r} is not MAJOR.MINOR.PATCH")
    ours = major_of(FORMAT_VERSION)
    major = int(m.group(1))
    if major not in (ours, LEGACY_MAJOR):
        newer = "a newer" if major > ours else "an older"
        raise DatasetError(
            f"{where}: format_version {version} is {newer} major version than this "
            f"phri-data reads ({FORMAT_VERSION})"
        )


def verify_files(dataset_dir: str | os.PathLike[str], manifest: Manifest) -> list[str]:
    """Problems (one line each) of the listed files: missing, wrong size or checksum."""
    root, problems = Path(dataset_dir), []
    for rel, entry in sorted(manifest.files.items()):
        p = dataset_path(root, rel)
        if not p.is_file():
            problems.append(f"{rel}: missing")
        elif (size := p.stat().st_size) != entry.bytes:
            problems.append(f"{rel}: {size} bytes, manifest says {entry.bytes}")
        elif sha256_file(p) != entry.sha256:
            problems.append(f"{rel}: sha256 differs from the manifest")
    return problems


def _field(obj: dict[str, Any], key: str, kind: type, path: Path) -> Any:
    if key not in obj:
        raise DatasetError(f"{path}: missing field {key!r}")
    value = obj[key]
    if not isinstance(value, kind) or (kind is int and isinstance(value, bool)):
        raise DatasetError(f"{path}: field {key!r} must be a {kind.__name__}, got {value!r:.80}")
    return value


def _check_sessions(sessions: list[Any], path: Path) -> None:
    for s in sessions:
        if not isinstance(s, str) or not s:
            raise DatasetError(f"{path}: sessions entry {s!r} is not a non-empty string")
    dupes = sorted(s for s, n in Counter(sessions).items() if n > 1)
    if dupes:
        raise DatasetError(f"{path}: duplicate session ids {dupes}")
