"""Paths inside a dataset directory: the manifest's two files, which file belongs to which
session, and the checks that keep every listed path inside the dataset (docs/format.md)."""

from __future__ import annotations

import os
import re
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Final

from phri_data.errors import DatasetError

MANIFEST_NAME: Final = "dataset.json"
FILE_TABLE: Final = "tables/files.parquet"
"""The file table (module docstring); like ``dataset.json`` itself it lists no entry of its own."""
_SESSION_FILE: Final = re.compile(r"^(?:sessions/(.+)\.mcap|tables/steps/(.+)\.parquet)$")
STEPS_DIR: Final = "tables/steps/"


def session_of(rel: str) -> str | None:
    """The session id of a per-session file path (MCAP or steps table), else None."""
    m = _SESSION_FILE.match(rel)
    return None if m is None else (m.group(1) or m.group(2))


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
