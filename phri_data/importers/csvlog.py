"""Parsing the study log files, with errors that name the file, the line and the bad value.

Two CSV layouts occur in the public Jaco study logs (``abajcsy/iact_control``):

* **row-major** (CoRL 2017): every line is ``name,v1,v2,...`` — one *variable* per line, one
  *sample* per column (`read_row_major`). A file may start with ``key: value`` header lines
  (``total_trajT: 16.8`` in ``tracked/``), returned separately.
* **column-major** (HRI 2018, converted from pickles): every line is one sample, ``N`` numbers
  per line, no header (`read_matrix`).

Every number must parse as a finite float; every row of a file must have the same number of
values. A violation raises `StudyLogError` with ``<path>:<line>: <problem>`` (lines are
1-based; "column" counts the values of a line from 1, not counting a row-major line's name).
An empty file, a missing or misnamed row, a short row or a short line (what a truncated copy
looks like) are errors too. (Some original files lack the final newline, so that is allowed;
a cut exactly at the end of a column-major line cannot be told from a shorter log.)

Also here: `parse_session_name`, which splits a file name such as ``force101B2.csv`` into
participant / task / method / attempt by a per-study pattern.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import DatasetError

Array = NDArray[np.float64]


class StudyLogError(DatasetError):
    """A study log folder, file name or file cannot be imported (names file, line, value)."""


@dataclass(frozen=True)
class RowMajorTable:
    """A row-major CSV: ``rows[name]`` (n_samples,) float64, ``lines[name]`` its 1-based line,
    ``header`` the ``key: value`` lines before the data (values as floats). ``cut_values``:
    how many values the last row lacks (only with ``allow_cut_last_row``, else 0)."""

    path: Path
    rows: dict[str, Array]
    lines: dict[str, int]
    header: dict[str, float] = field(default_factory=dict)
    cut_values: int = 0

    @property
    def n_samples(self) -> int:
        """Samples (columns) per row."""
        return len(next(iter(self.rows.values()))) if self.rows else 0

    def stack(self, names: tuple[str, ...]) -> Array:
        """The named rows as one (n_samples, len(names)) array, in the given order."""
        return np.stack([self.rows[n] for n in names], axis=1)


@dataclass(frozen=True)
class Matrix:
    """A column-major CSV: ``values`` (n_lines, n_cols) float64 and the 1-based ``lines``."""

    path: Path
    values: Array
    lines: NDArray[np.int64]


def read_text(path: Path) -> list[str]:
    """The lines of a text file; StudyLogError if it is missing, unreadable or empty."""
    if not path.is_file():
        raise StudyLogError(f"{path}: file is missing")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as err:
        raise StudyLogError(f"{path}: cannot read: {err}") from err
    if not text.strip():
        raise StudyLogError(f"{path}: file is empty (truncated copy?)")
    return text.splitlines()


def parse_numbers(path: Path, line_no: int, cells: list[str]) -> Array:
    """Finite float64 values of `cells` (the cells of line `line_no`)."""
    try:
        values = np.array(cells, dtype=np.float64)
    except ValueError:
        for k, cell in enumerate(cells, start=1):
            try:
                float(cell)
            except ValueError:
                raise StudyLogError(
                    f"{path}:{line_no}: column {k}: {cell.strip()!r} is not a number"
                ) from None
        raise StudyLogError(f"{path}:{line_no}: not a list of numbers") from None
    if not np.isfinite(values).all():
        k = int(np.flatnonzero(~np.isfinite(values))[0])
        raise StudyLogError(f"{path}:{line_no}: column {k + 1}: {cells[k]!r} is not finite")
    return values


COMPLETE_NUMBER: Final = re.compile(r"-?\d+\.\d{6}")
"""How the studies wrote every number (``%f``): a last cell not of this form was cut off."""


def read_row_major(
    path: Path,
    names: tuple[str, ...],
    header_keys: tuple[str, ...] = (),
    *,
    allow_cut_last_row: bool = False,
) -> RowMajorTable:
    """A row-major file whose rows are exactly `names` (in this order), after the header lines
    `header_keys` (``key: value``, in this order). Every row has the same number of values.

    ``allow_cut_last_row``: a file that ends inside its last row (no final newline) may have
    a shorter last row; a cut-off last number (not written with 6 decimals) is dropped, and
    ``cut_values`` says how many values the last row lacks.
    """
    lines = read_text(path)
    cut_ok = allow_cut_last_row and not path.read_bytes().endswith(b"\n")
    if cut_ok and lines and not COMPLETE_NUMBER.fullmatch(lines[-1].rsplit(",", 1)[-1].strip()):
        lines[-1] = lines[-1].rsplit(",", 1)[0]
    header: dict[str, float] = {}
    for i, key in enumerate(header_keys):
        line_no = i + 1
        text = lines[i] if i < len(lines) else ""
        head, sep, value = text.partition(":")
        if not sep or head.strip() != key:
            raise StudyLogError(f"{path}:{line_no}: expected a header line '{key}: <number>'")
        header[key] = float(parse_numbers(path, line_no, [value.strip()])[0])
    body = lines[len(header_keys) :]
    if len(body) != len(names):
        raise StudyLogError(
            f"{path}: {len(body)} data lines after the header, expected {len(names)} "
            f"({', '.join(names)}) (truncated or extra lines?)"
        )
    rows: dict[str, Array] = {}
    line_of: dict[str, int] = {}
    width = -1
    for i, (text, name) in enumerate(zip(body, names, strict=True)):
        line_no = len(header_keys) + i + 1
        cells = text.split(",")
        if cells[0].strip() != name:
            raise StudyLogError(
                f"{path}:{line_no}: row name {cells[0].strip()!r}, expected {name!r}"
            )
        values = parse_numbers(path, line_no, cells[1:]) if len(cells) > 1 else np.empty(0)
        last = i == len(names) - 1
        if width < 0:
            width = values.size
        elif values.size != width and not (cut_ok and last and values.size < width):
            raise StudyLogError(
                f"{path}:{line_no}: row {name!r} has {values.size} values, the rows above "
                f"have {width} (truncated file?)"
            )
        rows[name], line_of[name] = values, line_no
    if width == 0:
        raise StudyLogError(f"{path}:{len(header_keys) + 1}: rows hold no samples")
    cut = width - rows[names[-1]].size
    return RowMajorTable(path=path, rows=rows, lines=line_of, header=header, cut_values=cut)


def read_matrix(path: Path, n_cols: int) -> Matrix:
    """A column-major file: every line holds exactly `n_cols` numbers."""
    lines = read_text(path)
    values = np.empty((len(lines), n_cols))
    for i, text in enumerate(lines):
        cells = text.split(",")
        if len(cells) != n_cols:
            raise StudyLogError(
                f"{path}:{i + 1}: {len(cells)} values, expected {n_cols} (truncated file?)"
            )
        values[i] = parse_numbers(path, i + 1, cells)
    return Matrix(path=path, values=values, lines=np.arange(1, len(lines) + 1, dtype=np.int64))


def read_json(path: Path) -> Any:
    """A JSON file's value; StudyLogError naming file and line on a syntax error."""
    lines = read_text(path)
    try:
        return json.loads("\n".join(lines))
    except json.JSONDecodeError as err:
        raise StudyLogError(f"{path}:{err.lineno}: invalid JSON: {err.msg}") from err


def check_increasing(path: Path, where: str, t_s: Array, *, min_step_ms: int = 1) -> None:
    """Raise unless the sample times `t_s` (s) are >= 0 and increase by at least `min_step_ms`
    ms (1: the import's time resolution, for samples that become rows of the steps table;
    0: merely non-decreasing, for weight updates, which may come < 1 ms apart); `where`
    names the row or column (e.g. "line 2 (time)")."""
    if t_s.size and t_s[0] < 0:
        raise StudyLogError(f"{path}: {where}: first time {t_s[0]} s is negative")
    steps = np.diff(np.round(t_s * 1000.0)) if min_step_ms else np.diff(t_s)
    if steps.size and steps.min() < min_step_ms:
        k = int(np.argmin(steps))
        rule = f"by >= {min_step_ms} ms" if min_step_ms else "or stay"
        raise StudyLogError(
            f"{path}: {where}: time does not increase ({rule}) from sample {k + 1} "
            f"(t={t_s[k]:.6f} s) to sample {k + 2} (t={t_s[k + 1]:.6f} s)"
        )


@dataclass(frozen=True, order=True)
class SessionKey:
    """Participant × task × method × attempt of one study session (task = study task number)."""

    participant: int
    task: int
    method: str
    attempt: int


def parse_session_name(path: Path, kind: str, pattern: re.Pattern[str]) -> SessionKey:
    """The `SessionKey` of a file named ``<kind><...>.<ext>``; `pattern` matches the part
    between kind and extension with groups (participant, task, method, attempt)."""
    stem = path.name.rsplit(".", 1)[0]
    match = pattern.fullmatch(stem[len(kind) :]) if stem.startswith(kind) else None
    if match is None:
        raise StudyLogError(
            f"{path}: file name does not parse as {kind}<participant><task><method><attempt>"
            f"{path.suffix} (pattern {pattern.pattern!r} after {kind!r})"
        )
    participant, task, method, attempt = match.groups()
    return SessionKey(int(participant), int(task), method, int(attempt))
