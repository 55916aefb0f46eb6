"""State and file operations of `phri dataset repair`: every replaced file is kept in a backup.

``DIR/.repair-backup/<n>/`` (n = 1, 2, ... per repair run) mirrors the dataset layout. A file is
*replaced* by writing its new content to a temporary sibling, hard-linking (or, where links are
not supported, copying) the old file into the backup folder, and renaming the new content over
it: at every moment the dataset path holds either the old or the new complete file, and the old
bytes are never deleted. Stray files are *moved* into the backup (a rename keeps every byte).
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from phri_data.datasets.integrity.checks import BACKUP_DIR, mcap_rel
from phri_data.datasets.integrity.verify import Problem
from phri_data.errors import DatasetError
from phri_data.faults import NO_FAULTS, Faults, Stage
from phri_data.store.atomic import atomic_path, fsync_dir
from phri_data.store.manifest import Manifest
from phri_data.store.mcapfile.decode import DecodedSession, decode_session


@dataclass
class Backup:
    """The backup folder of one repair run, created on first use."""

    root: Path
    actions: list[tuple[str, str]] = field(default_factory=list)
    """(dataset-relative file, what was done), in order."""
    _dir: Path | None = None
    faults: Faults = NO_FAULTS
    """Crash-test stages of every move, replace and install (`phri_data.faults`)."""

    @property
    def folder(self) -> Path:
        """``root/.repair-backup/<n>``, created now if needed."""
        if self._dir is None:
            base = self.root / BACKUP_DIR
            taken = (
                [int(p.name) for p in base.glob("*") if p.name.isdigit()] if base.is_dir() else []
            )
            self._dir = base / str(max(taken, default=0) + 1)
            try:
                self._dir.mkdir(parents=True)
            except OSError as err:
                raise DatasetError(f"{self._dir}: cannot create the backup folder: {err}") from err
        return self._dir

    @property
    def used(self) -> bool:
        return self._dir is not None

    def note(self, rel: str, what: str) -> None:
        self.actions.append((rel, what))

    def keep(self, rel: str) -> Path:
        """Put a copy of ``root/rel`` into the backup (hard link, else copy); returns it."""
        src, dst = self.root / rel, self.folder / rel
        try:
            dst.parent.mkdir(parents=True, exist_ok=True)
            try:
                os.link(src, dst)
            except OSError:
                shutil.copy2(src, dst)
        except OSError as err:
            raise DatasetError(f"{src}: cannot back up to {dst}: {err}") from err
        fsync_dir(dst.parent)
        return dst

    def move(self, rel: str, why: str) -> None:
        """Move ``root/rel`` into the backup (for a stray file such as a leftover temporary)."""
        src, dst = self.root / rel, self.folder / rel
        try:
            dst.parent.mkdir(parents=True, exist_ok=True)
            os.replace(src, dst)
        except OSError as err:
            raise DatasetError(f"{src}: cannot move to {dst}: {err}") from err
        self.faults.reach(Stage.BACKUP_MOVED, dst)
        self.note(rel, f"moved to {dst.relative_to(self.root).as_posix()} ({why})")

    def replace(self, rel: str, write: Callable[[Path], Any], what: str) -> None:
        """Write new content for ``root/rel`` through ``write(tmp_path)`` and put it in place,
        keeping the old file (if any) in the backup."""
        dest = self.root / rel
        existed = dest.exists()
        with atomic_path(dest, make_parents=True, faults=self.faults) as tmp:
            write(tmp)
            if existed:
                kept = self.keep(rel)
                what += f"; the old file is in {kept.relative_to(self.root).as_posix()}"
        self.note(rel, what)

    def install(self, rel: str, new_file: Path, what: str) -> None:
        """Rename the finished ``new_file`` (same filesystem) onto ``root/rel``, keeping the old."""
        dest = self.root / rel
        self.faults.reach(Stage.TMP_WRITTEN, dest)
        if dest.exists():
            kept = self.keep(rel)
            what += f"; the old file is in {kept.relative_to(self.root).as_posix()}"
        self.faults.reach(Stage.BEFORE_RENAME, dest)
        try:
            os.replace(new_file, dest)
        except OSError as err:
            raise DatasetError(f"{dest}: cannot install the repaired file: {err}") from err
        self.faults.reach(Stage.AFTER_RENAME, dest)
        fsync_dir(dest.parent)
        self.note(rel, what)


@dataclass
class RepairState:
    """What the repair steps share: the dataset, its (leniently read) manifest and findings."""

    root: Path
    manifest: Manifest
    backup: Backup
    unfixed: list[Problem] = field(default_factory=list)
    complete: dict[str, bool] = field(default_factory=dict)
    """Session id -> its MCAP is intact (True) or recovered / missing / unrecoverable (False)."""
    changed_mcaps: set[str] = field(default_factory=set)
    """Sessions whose intact MCAP differs from the manifest's checksum (tables may be stale)."""
    added: set[str] = field(default_factory=set)
    """Complete sessions found on disk that the manifest did not list."""
    sessions: list[str] = field(default_factory=list)
    """The repaired dataset's sessions, in order."""
    validated: set[str] = field(default_factory=set)
    """Files repair checked or wrote: their manifest entries are recomputed."""
    decoded: dict[str, DecodedSession] = field(default_factory=dict)
    feedback_messages: dict[str, dict[str, int]] = field(default_factory=dict)
    """Session id -> messages per feedback table view name in its intact MCAP."""

    def decode(self, sid: str) -> DecodedSession:
        """The session's MCAP decoded (cached)."""
        if sid not in self.decoded:
            self.decoded[sid] = decode_session(self.root / mcap_rel(sid))
        return self.decoded[sid]
