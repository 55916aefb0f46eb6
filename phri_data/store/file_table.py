"""The file table ``tables/files.parquet`` (`FILE_TABLE_SCHEMA`): every listed session and
file of a dataset, with sizes and sha256, read into a `FileTable` by vectorised checks
(docs/format.md, docs/scale.md)."""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path
from typing import Any, Final

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from phri_data.errors import DatasetError
from phri_data.store.paths import STEPS_DIR, check_relative_path, session_of

FILE_TABLE_SCHEMA: Final = pa.schema(
    [
        ("session_id", pa.string()),
        ("path", pa.string()),
        ("bytes", pa.int64()),
        ("sha256", pa.binary(32)),
    ]
)
"""session_id: a listed session (``path`` null) or the owner of a file (null: dataset-wide);
path: dataset-relative POSIX path; bytes: size; sha256: the 32-byte digest."""
_INDEX_AFTER: Final = 8
"""Lookups in a `FileTable` answered by a column scan before it builds its path index."""
_PLAIN_PATH: Final = r"^[A-Za-z0-9_][A-Za-z0-9_.-]*(/[A-Za-z0-9_][A-Za-z0-9_.-]*)*$"
"""Paths that pass `check_relative_path` for sure (checked vectorised; others one by one)."""
_SESSION_ID: Final = r"^[A-Za-z0-9][A-Za-z0-9_.-]*$"


@dataclass(frozen=True)
class FileEntry:
    """Checksum (64 lowercase hex) and size (bytes) of one dataset file."""

    sha256: str
    bytes: int


class FileTable(Mapping[str, FileEntry]):
    """The listed files as a read-only mapping path -> `FileEntry`, backed by Arrow columns.

    Sums and prefix counts are vectorised (`total_bytes`, `count_under`); the path index is built
    on the first lookup only (what `verify`, `merge` and `split` need, not `info` or `sql`).
    """

    def __init__(self, paths: pa.Array, sizes: pa.Array, digests: pa.Array) -> None:
        self.paths, self.sizes, self.digests = paths, sizes, digests
        self._lookups = 0

    @cached_property
    def _entries(self) -> dict[str, FileEntry]:
        return {
            p: FileEntry(d.hex(), s)
            for p, s, d in zip(
                self.paths.to_pylist(),
                self.sizes.to_pylist(),
                self.digests.to_pylist(),
                strict=True,
            )
        }

    def __getitem__(self, rel: str) -> FileEntry:
        if "_entries" in self.__dict__ or self._lookups >= _INDEX_AFTER:
            return self._entries[rel]
        self._lookups += 1  # a few lookups (open_dataset's) scan the column instead
        i = pc.index(self.paths, rel).as_py()
        if i < 0:
            raise KeyError(rel)
        return FileEntry(self.digests[i].as_py().hex(), self.sizes[i].as_py())

    def __contains__(self, rel: object) -> bool:
        if not isinstance(rel, str):
            return False
        try:
            self[rel]
        except KeyError:
            return False
        return True

    def __iter__(self) -> Iterator[str]:
        return iter(self._entries)

    def __len__(self) -> int:
        return len(self.paths)

    def total_bytes(self, suffix: str = "") -> int:
        """Summed size of the files whose path ends with ``suffix``."""
        sizes = self.sizes if not suffix else self.sizes.filter(pc.ends_with(self.paths, suffix))
        return int(pc.sum(sizes).as_py() or 0)

    def count_under(self, prefix: str) -> int:
        """How many paths start with ``prefix``."""
        return int(pc.sum(pc.starts_with(self.paths, prefix)).as_py() or 0)


def total_bytes(files: Mapping[str, FileEntry], suffix: str = "") -> int:
    """Summed size (bytes) of the listed files whose path ends with ``suffix``."""
    if isinstance(files, FileTable):
        return files.total_bytes(suffix)
    return sum(e.bytes for rel, e in files.items() if rel.endswith(suffix))


def count_under(files: Mapping[str, FileEntry], prefix: str) -> int:
    """How many listed paths start with ``prefix``."""
    if isinstance(files, FileTable):
        return files.count_under(prefix)
    return sum(rel.startswith(prefix) for rel in files)


def parquet_file_table(data: bytes, where: Path) -> pa.Table:
    """Parse a file table's bytes; DatasetError unless it has `FILE_TABLE_SCHEMA`'s columns."""
    try:
        table = pq.read_table(pa.BufferReader(data))
    except (pa.ArrowException, OSError, ValueError) as err:
        raise DatasetError(f"{where}: not a readable Parquet file: {err}") from err
    for f in FILE_TABLE_SCHEMA:
        if f.name not in table.column_names:
            raise DatasetError(f"{where}: missing column {f.name!r}")
        if table.schema.field(f.name).type != f.type:
            got = table.schema.field(f.name).type
            raise DatasetError(f"{where}: column {f.name!r} is {got}, expected {f.type}")
    return table


def parse_file_table(table: pa.Table) -> tuple[FileTable, pa.Array, list[str]]:
    """The valid files and session ids of a file table, and one problem per invalid row (row
    number, field, value: the row is left out). Vectorised (~1 s for 10^6 sessions); paths
    outside the plain pattern are checked one by one with `check_relative_path`."""
    marker = _mask(pc.is_null(table.column("path")))
    k = int(marker.sum())
    if marker[:k].all():  # the writer's order: session rows, then file rows (no copy)
        s_rows, f_rows = np.arange(k), np.arange(k, len(table))
        s_part, f_part = table.slice(0, k), table.slice(k)
    else:
        s_rows, f_rows = np.flatnonzero(marker), np.flatnonzero(~marker)
        s_part, f_part = table.take(pa.array(s_rows)), table.take(pa.array(f_rows))
    problems: dict[int, str] = {}
    s_bad, s_ids, s_msgs = _session_rows(s_part)
    f_bad, f_msgs = _file_rows(f_part)
    for rows, bad, msgs in ((s_rows, s_bad, s_msgs), (f_rows, f_bad, f_msgs)):
        for i in np.flatnonzero(bad):
            problems[int(rows[i])] = f"row {rows[i]}: {msgs[int(i)]}"
    s_ok = np.flatnonzero(~s_bad)
    f_ok = pa.array(np.flatnonzero(~f_bad))
    files = f_part.take(f_ok) if len(f_ok) < f_part.num_rows else f_part
    ids = s_ids if len(s_ok) == len(s_ids) else s_ids.take(pa.array(s_ok))
    ft = FileTable(*(files.column(c).combine_chunks() for c in ("path", "bytes", "sha256")))
    return ft, ids, [problems[i] for i in sorted(problems)]


def _session_rows(part: pa.Table) -> tuple[np.ndarray, pa.Array, dict[int, str]]:
    """Bad-row mask, ids and messages of the session rows (``path`` null)."""
    sid = part.column("session_id").combine_chunks()
    msgs: dict[int, str] = {}
    plain = _mask(pc.match_substring_regex(sid, _SESSION_ID)) & ~_mask(
        pc.match_substring(sid, "..")
    )
    _flag(msgs, ~plain, lambda i: f"session_id {sid[i].as_py()!r} is not valid")
    extra = _mask(pc.is_valid(part.column("bytes"))) | _mask(pc.is_valid(part.column("sha256")))
    _flag(msgs, extra, lambda i: "a session row has bytes or sha256")
    return _bad_with_repeats(sid, msgs, "duplicate session id"), sid, msgs


def _file_rows(part: pa.Table) -> tuple[np.ndarray, dict[int, str]]:
    """Bad-row mask and messages of the file rows."""
    sid = part.column("session_id").combine_chunks()
    path = part.column("path").combine_chunks()
    size = part.column("bytes").combine_chunks()
    msgs: dict[int, str] = {}
    _flag(msgs, _mask(pc.is_null(part.column("sha256"))), lambda i: "sha256 is null")
    negative = _mask(pc.is_null(size)) | _mask(pc.less(size, 0))
    _flag(msgs, negative, lambda i: f"bytes = {size[i].as_py()!r} is not a size")
    owned = _mask(pc.equal(path, pc.binary_join_element_wise("sessions/", sid, ".mcap", "")))
    owned |= _mask(pc.equal(path, pc.binary_join_element_wise(STEPS_DIR, sid, ".parquet", "")))
    wrong = _mask(pc.is_valid(sid)) & ~owned
    for i in np.flatnonzero(_mask(pc.is_null(sid))):  # dataset-wide files: a few
        wrong[i] = session_of(str(path[int(i)].as_py())) is not None
    _flag(
        msgs,
        wrong,
        lambda i: f"session_id {sid[i].as_py()!r} is not the session of {path[i].as_py()!r}",
    )
    for i in np.flatnonzero(~_mask(pc.match_substring_regex(path, _PLAIN_PATH))):
        try:
            check_relative_path(str(path[int(i)].as_py()), "path")
        except DatasetError as err:
            msgs.setdefault(int(i), f"{str(err).removeprefix('path: ')} (entry ignored)")
    return _bad_with_repeats(path, msgs, "duplicate path"), msgs


def _bad_with_repeats(values: pa.Array, msgs: dict[int, str], what: str) -> np.ndarray:
    """Mask of the rows `msgs` names, plus each later repeat of a value among the other rows
    (added to `msgs` as ``what 'value'``)."""
    bad = np.zeros(len(values), bool)
    bad[list(msgs)] = True
    keep = np.flatnonzero(~bad)
    for i in keep[_later_repeats(values.take(pa.array(keep)) if bad.any() else values)]:
        msgs[int(i)] = f"{what} {values[int(i)].as_py()!r}"
        bad[i] = True
    return bad


def _flag(msgs: dict[int, str], mask: np.ndarray, message: Any) -> None:
    for i in np.flatnonzero(mask):
        msgs.setdefault(int(i), message(int(i)))


def _mask(array: pa.Array) -> np.ndarray:
    return np.asarray(pc.fill_null(array, False).to_numpy(zero_copy_only=False), dtype=bool)


def _later_repeats(values: pa.Array) -> np.ndarray:
    """Mask of the values that occurred before (vectorised when there are none: strictly
    increasing, as the writer sorts paths, or as many distinct values as values)."""
    n = len(values)
    none = np.zeros(n, bool)
    if n < 2 or _mask(pc.greater(values[1:], values[: n - 1])).all():
        return none
    if pc.count_distinct(values).as_py() == n:
        return none
    seen: set[Any] = set()
    for i, v in enumerate(values.to_pylist()):
        none[i] = v in seen
        seen.add(v)
    return none
