"""Fault injection for crash tests: SIGKILL this process at a named write stage.

Every command that writes a dataset (``record``, ``import``, ``dataset repair``, ``dataset
merge``, ``dataset split``) passes through the stages of `Stage` while it writes. Nothing
happens unless the environment variable ``PHRI_FAULT`` is set when the command starts::

    PHRI_FAULT=<stage>[:<n>]    SIGKILL the process the n-th time <stage> is reached (n >= 1,
                                default 1), e.g. PHRI_FAULT=before-manifest:2

``PHRI_FAULT_LOG=<file>`` appends one line ``<stage> <path>`` to ``<file>`` each time a stage
is reached (before any kill), so that a test can list the stages an uninterrupted run passes
through and then kill at each of them. A malformed ``PHRI_FAULT`` (unknown stage, n < 1) is a
`ConfigError` before anything is written.

Counting: a command creates one `Faults` from the environment when it starts
(`Faults.from_env`) and hands it to every writer it uses, so n counts every occurrence of the
stage in that process, in write order. Work sent to a pool worker (``--jobs`` > 1, ``--executor
ray``) gets a copy that counts from zero in the worker, and the kill ends that worker only (the
command then fails on the lost worker): the crash tests run with ``--jobs 1``.

Cost when unset: a `Faults` with no stage and no log; `Faults.reach` is two attribute tests.
The MCAP writer reaches a stage once per flushed chunk (about once per simulated second).
The stages of each command are listed in `COMMAND_STAGES`; `tests/e2e/test_fault_kills.py`
kills at every one of them.
"""

from __future__ import annotations

import os
import signal
from collections.abc import Mapping
from enum import StrEnum
from pathlib import Path
from typing import Final

from phri_data.errors import ConfigError

FAULT_ENV: Final = "PHRI_FAULT"
FAULT_LOG_ENV: Final = "PHRI_FAULT_LOG"


class Stage(StrEnum):
    """A point in a write where a crash leaves a distinct state on disk."""

    MCAP_CHUNK = "mcap-chunk"
    """A session MCAP's pending messages were written as a chunk and flushed to the OS
    (`SessionMcapWriter.flush`: after the preamble and every simulated second)."""
    MCAP_CLOSED = "mcap-closed"
    """A session MCAP is complete (summary, footer, fsync); nothing else of its session is
    written yet (no steps table; an imported MCAP still has its temporary name)."""
    TMP_WRITTEN = "tmp-written"
    """A file's new content is complete under its temporary name, not yet fsynced (atomic
    writes; repair: a rebuilt MCAP or regenerated table before it is installed)."""
    BEFORE_RENAME = "before-rename"
    """The temporary file (merge/split: the new dataset's temporary folder) is fsynced, not yet
    renamed onto its name (repair: the old file is already linked into the backup)."""
    AFTER_RENAME = "after-rename"
    """Renamed onto its name; the directory holding it is not yet fsynced."""
    FILE_COPIED = "file-copied"
    """merge/split: one session file was copied (and fsynced) into the temporary folder."""
    BACKUP_MOVED = "backup-moved"
    """repair: a stray file (e.g. a leftover temporary) was moved into ``.repair-backup/<n>/``."""
    BEFORE_MANIFEST = "before-manifest"
    """Every data file of this commit is written; ``dataset.json`` is not yet rewritten."""
    FILE_TABLE = "file-table"
    """The new file table ``tables/files.parquet`` is in place; ``dataset.json`` still names
    the previous one (its sha256 no longer matches until it is rewritten)."""
    AFTER_MANIFEST = "after-manifest"
    """``dataset.json`` was written and its directory fsynced."""


STAGES: Final = tuple(Stage)
"""Every stage, in the order of the enum (the test matrix iterates over it)."""

_FILE_STAGES: Final = (Stage.TMP_WRITTEN, Stage.BEFORE_RENAME, Stage.AFTER_RENAME)
_MANIFEST_STAGES: Final = (Stage.BEFORE_MANIFEST, Stage.FILE_TABLE, Stage.AFTER_MANIFEST)
COMMAND_STAGES: Final[Mapping[str, tuple[Stage, ...]]] = {
    "record": (Stage.MCAP_CHUNK, Stage.MCAP_CLOSED, *_FILE_STAGES, *_MANIFEST_STAGES),
    "import": (Stage.MCAP_CHUNK, Stage.MCAP_CLOSED, *_FILE_STAGES, *_MANIFEST_STAGES),
    "repair": (*_FILE_STAGES, Stage.BACKUP_MOVED, *_MANIFEST_STAGES),
    "merge": (Stage.FILE_COPIED, *_FILE_STAGES, *_MANIFEST_STAGES),
    "split": (Stage.FILE_COPIED, *_FILE_STAGES, *_MANIFEST_STAGES),
}
"""The stages each writing command reaches (repair: on a dataset with a leftover temporary
file, a damaged MCAP and a missing table; the other commands always)."""


class Faults:
    """Where to kill the process (``stage``, its ``nth`` occurrence) and where to log stages.

    ``Faults()`` (see `NO_FAULTS`) does nothing. One object counts the occurrences of its
    stage; create one per command with `from_env` and pass it to the writers.
    """

    __slots__ = ("_seen", "log", "nth", "stage")

    def __init__(self, stage: Stage | None = None, nth: int = 1, log: Path | None = None) -> None:
        if nth < 1:
            raise ConfigError(f"{FAULT_ENV}: the occurrence must be >= 1, got {nth}")
        self.stage, self.nth, self.log = stage, nth, log
        self._seen = 0

    @classmethod
    def from_env(cls, environ: Mapping[str, str] | None = None) -> Faults:
        """Parse ``PHRI_FAULT`` and ``PHRI_FAULT_LOG`` (module docstring) from ``environ``
        (default `os.environ`); ConfigError naming the variable when malformed."""
        env = os.environ if environ is None else environ
        spec, log = env.get(FAULT_ENV, ""), env.get(FAULT_LOG_ENV, "")
        if not spec:
            return cls(log=Path(log) if log else None)
        name, _, count = spec.partition(":")
        try:
            stage = Stage(name)
        except ValueError:
            names = ", ".join(STAGES)
            raise ConfigError(
                f"{FAULT_ENV}={spec}: unknown stage {name!r} (one of {names})"
            ) from None
        try:
            nth = int(count) if count else 1
        except ValueError:
            raise ConfigError(
                f"{FAULT_ENV}={spec}: {count!r} is not an occurrence number"
            ) from None
        return cls(stage, nth, Path(log) if log else None)

    @property
    def active(self) -> bool:
        """True when this object may kill or log."""
        return self.stage is not None or self.log is not None

    def reach(self, stage: Stage, where: str | os.PathLike[str] = "") -> None:
        """Note that ``stage`` was reached (at file ``where``); SIGKILL the process if it is the
        chosen stage's n-th occurrence."""
        if self.log is not None:
            with self.log.open("a", encoding="utf-8") as f:
                f.write(f"{stage.value} {os.fspath(where)}\n")
        if stage is not self.stage:
            return
        self._seen += 1
        if self._seen == self.nth:
            os.kill(os.getpid(), signal.SIGKILL)

    def __getstate__(self) -> tuple[Stage | None, int, Path | None]:
        return (self.stage, self.nth, self.log)

    def __setstate__(self, state: tuple[Stage | None, int, Path | None]) -> None:
        self.stage, self.nth, self.log = state
        self._seen = 0  # a copy sent to a worker counts from zero

    def __repr__(self) -> str:
        return f"Faults(stage={self.stage!r}, nth={self.nth}, log={self.log!r})"


NO_FAULTS: Final = Faults()
"""The default of every writer: no stage, no log (it never counts, so it is never mutated)."""
