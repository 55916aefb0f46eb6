"""``dataset.json``: the manifest of a dataset directory (docs/format.md).

Content (JSON, sorted keys, indent 2, trailing newline, written atomically)::

    {"format_version": "1.4.0", "name": ..., "created_by": "phri-data <version>",
     "generator": {resolved generator config}, "sessions": [session ids in order],
     "files": {"sessions/a.mcap": {"sha256": "<64 hex>", "bytes": 123}, ...},
     "provenance": {"python": "3.11.7", "packages": {"mujoco": "4.1.0", ...}}}

``provenance`` (added in 1.1.0, optional: a 1.0 manifest has none) names the versions of the
packages that computed the numbers (`phri_data.provenance`).

``files`` lists every data file by its relative POSIX path (no absolute paths, no ``..``,
no backslashes). Compatibility follows semver on `FORMAT_VERSION`: a manifest of the same
major version is read (older or newer minor/patch: minors only add optional content); another
major version is refused with a DatasetError naming both versions.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections import Counter
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any, Final

from phri_data import __version__
from phri_data.errors import DatasetError
from phri_data.faults import NO_FAULTS, Faults, Stage
from phri_data.provenance import FIELD as PROVENANCE
from phri_data.provenance import provenance_problem
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.atomic import atomic_write_bytes, is_temporary

MANIFEST_NAME: Final = "dataset.json"
CREATED_BY: Final = f"phri-data {__version__}"
_SEMVER: Final = re.compile(r"^(0|[1-9]\d*)\.(0|[1-9]\d*)\.(0|[1-9]\d*)$")
_SHA256: Final = re.compile(r"^[0-9a-f]{64}$")


@dataclass(frozen=True)
class FileEntry:
    """Checksum and size of one dataset file."""

    sha256: str
    bytes: int


@dataclass(frozen=True)
class Manifest:
    """Parsed ``dataset.json``; ``files`` maps relative POSIX paths to their `FileEntry`."""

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

    def to_json(self) -> dict[str, Any]:
        """The JSON object (files sorted by path; no ``provenance`` key when None)."""
        recorded = {} if self.provenance is None else {PROVENANCE: self.provenance}
        return {
            **self.extra,
            **recorded,
            "format_version": self.format_version,
            "name": self.name,
            "created_by": self.created_by,
            "generator": dict(self.generator),
            "sessions": list(self.sessions),
            "files": {
                p: {"sha256": e.sha256, "bytes": e.bytes} for p, e in sorted(self.files.items())
            },
        }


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


def check_relative_path(rel: str, where: str = MANIFEST_NAME) -> str:
    """Return ``rel`` if it is a normalised relative POSIX path inside the dataset."""
    posix, win = PurePosixPath(rel), PureWindowsPath(rel)
    if not rel or posix.is_absolute() or win.drive or win.root or "\\" in rel:
        raise DatasetError(f"{where}: file path {rel!r} must be relative (POSIX, no drive)")
    if ".." in posix.parts or posix.as_posix() != rel or rel.startswith("./"):
        raise DatasetError(f"{where}: file path {rel!r} must be normalised and stay inside")
    return rel


def dataset_path(dataset_dir: str | os.PathLike[str], rel: str, where: str = MANIFEST_NAME) -> Path:
    """``dataset_dir / rel`` for a manifest path, refusing one that leaves the dataset: not
    normalised or absolute (`check_relative_path`), or resolving outside it through a symlink."""
    check_relative_path(rel, where)
    root = Path(dataset_dir)
    path = root / rel
    try:
        inside = path.resolve().is_relative_to(root.resolve())
    except (OSError, RuntimeError) as err:  # e.g. a symlink loop
        raise DatasetError(f"{where}: file path {rel!r} cannot be resolved: {err}") from err
    if not inside:
        raise DatasetError(f"{where}: file path {rel!r} resolves outside the dataset (symlink)")
    return path


def scan_files(dataset_dir: str | os.PathLike[str]) -> list[str]:
    """Relative POSIX paths of every regular file under the dataset, sorted; skips the
    manifest itself, leftover temporary files of interrupted atomic writes and hidden folders
    (names starting with ".", e.g. ``.repair-backup/``)."""
    root = Path(dataset_dir)
    out = []
    for p in sorted(root.rglob("*")):
        rel = p.relative_to(root).as_posix()
        hidden = any(part.startswith(".") for part in PurePosixPath(rel).parts[:-1])
        if p.is_file() and rel != MANIFEST_NAME and not is_temporary(p) and not hidden:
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
    """Write ``dataset.json`` atomically, listing ``files`` (default: `scan_files`).

    ``files`` may map paths to sha256 hex digests already computed (e.g. by the worker that
    wrote the file); other files are hashed here. Sizes are always read from disk.
    ``provenance``: the package versions behind the numbers (writers pass
    `current_provenance` or what they inherit; None writes no field). ``faults``: the stages
    ``before-manifest`` and ``after-manifest`` (`phri_data.faults`), and those of
    `atomic_write_bytes`.
    """
    root = Path(dataset_dir)
    faults.reach(Stage.BEFORE_MANIFEST, root / MANIFEST_NAME)
    known = dict(files) if isinstance(files, Mapping) else {}
    rels = scan_files(root) if files is None else sorted(files)
    entries = {}
    for rel in rels:
        p = dataset_path(root, rel)
        if not p.is_file():
            raise DatasetError(f"{p}: listed in the manifest but not a file")
        sha = known.get(rel) or sha256_file(p)
        if not _SHA256.match(sha):
            raise DatasetError(f"{p}: sha256 {sha!r} is not 64 lowercase hex digits")
        entries[rel] = FileEntry(sha256=sha, bytes=p.stat().st_size)
    why = None if provenance is None else provenance_problem(provenance)
    if why:
        raise DatasetError(f"{root / MANIFEST_NAME}: provenance {why}")
    manifest = Manifest(
        name=name,
        generator=dict(generator),
        sessions=tuple(sessions),
        files=entries,
        provenance=provenance,
    )
    _check_sessions(list(manifest.sessions), root / MANIFEST_NAME)
    try:
        text = json.dumps(manifest.to_json(), sort_keys=True, indent=2, allow_nan=False)
    except (TypeError, ValueError) as err:
        raise DatasetError(f"{root / MANIFEST_NAME}: generator config is not JSON: {err}") from err
    atomic_write_bytes(root / MANIFEST_NAME, (text + "\n").encode("utf-8"), faults)
    faults.reach(Stage.AFTER_MANIFEST, root / MANIFEST_NAME)
    return manifest


def read_manifest(dataset_dir: str | os.PathLike[str]) -> Manifest:
    """Read and validate ``dataset.json``; DatasetError naming the file and bad field."""
    path = Path(dataset_dir) / MANIFEST_NAME
    if not path.is_file():
        raise DatasetError(f"{path}: not found (is {dataset_dir} a phri-data dataset?)")
    try:
        obj = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, RecursionError) as err:
        raise DatasetError(f"{path}: unreadable: {type(err).__name__}: {err}") from err
    except json.JSONDecodeError as err:
        raise DatasetError(f"{path}: invalid JSON at line {err.lineno}: {err.msg}") from err
    if not isinstance(obj, dict):
        raise DatasetError(f"{path}: top level must be a JSON object, got {type(obj).__name__}")
    version = _field(obj, "format_version", str, path)
    check_format_version(version, str(path))
    files_obj = _field(obj, "files", dict, path)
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
    sessions = _field(obj, "sessions", list, path)
    _check_sessions(sessions, path)
    provenance = obj.get(PROVENANCE)
    why = None if provenance is None else provenance_problem(provenance)
    if why:
        raise DatasetError(f"{path}: field {PROVENANCE!r} {why}")
    known = {"format_version", "name", "created_by", "generator", "sessions", "files", PROVENANCE}
    return Manifest(
        format_version=version,
        name=_field(obj, "name", str, path),
        created_by=_field(obj, "created_by", str, path),
        generator=_field(obj, "generator", dict, path),
        sessions=tuple(sessions),
        files=files,
        extra={k: v for k, v in obj.items() if k not in known},
        provenance=provenance,
    )


def check_format_version(version: str, where: str = MANIFEST_NAME) -> None:
    """Accept ``version`` if it is semver with the same major as `FORMAT_VERSION`."""
    m = _SEMVER.match(version)
    if m is None:
        raise DatasetError(f"{where}: format_version {version!r} is not MAJOR.MINOR.PATCH")
    ours = int(FORMAT_VERSION.split(".")[0])
    major = int(m.group(1))
    if major != ours:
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
    if not isinstance(value, kind):
        raise DatasetError(f"{path}: field {key!r} must be a {kind.__name__}, got {value!r:.80}")
    return value


def _check_sessions(sessions: list[Any], path: Path) -> None:
    for s in sessions:
        if not isinstance(s, str) or not s:
            raise DatasetError(f"{path}: sessions entry {s!r} is not a non-empty string")
    dupes = sorted(s for s, n in Counter(sessions).items() if n > 1)
    if dupes:
        raise DatasetError(f"{path}: duplicate session ids {dupes}")
