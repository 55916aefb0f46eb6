"""Atomic file replacement: readers see either the old file or the complete new one.

Protocol (POSIX): write ``<name>.tmp-<pid>`` in the destination directory, flush + fsync it,
``os.replace`` it onto the destination, fsync the directory so the rename itself is durable.
On any error the temporary file is removed and the destination is left untouched. Temporary
names end in ``.tmp-<pid>`` so that `is_temporary` can skip leftovers of a crashed writer.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Final

from phri_data.errors import DatasetError
from phri_data.faults import NO_FAULTS, Faults, Stage

_TMP_RE: Final = re.compile(r"\.tmp-\d+$")


def temporary_path(path: Path) -> Path:
    """``<path>.tmp-<pid>``: the temporary sibling used while writing ``path``."""
    return path.with_name(f"{path.name}.tmp-{os.getpid()}")


def is_temporary(path: str | os.PathLike[str]) -> bool:
    """True for a leftover temporary file of an interrupted atomic write."""
    return _TMP_RE.search(os.fspath(path)) is not None


def fsync_dir(directory: Path) -> None:
    """fsync a directory (makes a rename in it durable); no-op where unsupported."""
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:  # e.g. platforms that cannot open directories
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


@contextmanager
def atomic_path(
    path: str | os.PathLike[str], make_parents: bool = False, faults: Faults = NO_FAULTS
) -> Iterator[Path]:
    """Yield a temporary path to write ``path`` through; commit it atomically on success.

    The body creates the temporary file by any means (``pyarrow.parquet.write_table``,
    ``open``, ...). Afterwards it is fsynced and renamed onto ``path`` and the directory is
    fsynced. If the body raises, the temporary file is deleted and the exception propagates.
    Raises DatasetError (naming the file) when the directory is missing (and not
    ``make_parents``) or the commit fails. ``faults``: the stages ``tmp-written``,
    ``before-rename`` and ``after-rename`` (`phri_data.faults`).
    """
    dest = Path(path)
    if make_parents and not dest.parent.is_dir():
        try:
            dest.parent.mkdir(parents=True, exist_ok=True)
        except OSError as err:
            raise DatasetError(f"{dest}: cannot create directory {dest.parent}: {err}") from err
    if not dest.parent.is_dir():
        raise DatasetError(f"{dest}: directory {dest.parent} does not exist")
    tmp = temporary_path(dest)
    try:
        yield tmp
        if not tmp.is_file():
            raise DatasetError(f"{dest}: nothing was written to {tmp.name}")
        faults.reach(Stage.TMP_WRITTEN, dest)
        with tmp.open("rb+") as f:
            f.flush()
            os.fsync(f.fileno())
        faults.reach(Stage.BEFORE_RENAME, dest)
        os.replace(tmp, dest)
        faults.reach(Stage.AFTER_RENAME, dest)
    except OSError as err:
        raise DatasetError(f"{dest}: atomic write failed: {err}") from err
    finally:
        tmp.unlink(missing_ok=True)
    fsync_dir(dest.parent)


def atomic_write_bytes(
    path: str | os.PathLike[str], data: bytes, faults: Faults = NO_FAULTS
) -> Path:
    """Write ``data`` to ``path`` atomically (see `atomic_path`); returns the path."""
    with atomic_path(path, faults=faults) as tmp, tmp.open("wb") as f:
        f.write(data)
    return Path(path)
