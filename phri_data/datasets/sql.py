"""`phri dataset sql`: DuckDB over a dataset's Parquet tables, read-only.

Each table is a view named after it: ``sessions`` (tables/sessions.parquet, one row per session
with the metrics of docs/metrics.md), ``corrections``, ``plans``, ``steps`` (every
``tables/steps/*.parquet``, one row per 1 kHz sample), from format 2.0.0 ``files`` (the
file table: path, session_id, bytes, sha256 hex) and from 2.1.0 ``comparisons``,
``demonstrations`` and ``estops`` (one row per feedback record; no rows in a dataset without
feedback of that kind). Only the views a query names are created.
"Mean effort per learner and task" is a query on ``sessions`` alone (it holds each session's
effort), so it never reads joint data:

    SELECT learner, task, avg(effort_l2_Nm) FROM sessions GROUP BY ALL

Read-only use only: a query must be a single SELECT statement (``WITH ...`` and set operations
included); anything else (COPY, ATTACH, CREATE, SET, PRAGMA, INSTALL, ...) is refused before it
runs. The connection is in-memory, created per query, with external access locked to the
dataset folder (``allowed_directories``, ``enable_external_access = false``, configuration
locked), so a query cannot read files outside the dataset or write any file. Results are Arrow
tables; `format_table` renders them as text.
"""

from __future__ import annotations

import os
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import duckdb
import pyarrow as pa

from phri_data.datasets.integrity.checks import FEEDBACK_ROW_TABLES, ROW_TABLES, STEPS_DIR
from phri_data.datasets.reader import open_intact
from phri_data.errors import DatasetError
from phri_data.store.file_table import FileEntry, count_under
from phri_data.store.paths import FILE_TABLE, MANIFEST_NAME

EFFORT_PER_LEARNER_AND_TASK = (
    "SELECT learner, task, count(*) AS sessions, avg(effort_l2_Nm) AS mean_effort_l2_Nm "
    "FROM sessions GROUP BY learner, task ORDER BY learner, task"
)
"""The scale benchmark's query (answered from sessions.parquet, no 1 kHz data read)."""


@contextmanager
def connect(
    root: str | os.PathLike[str], sql: str | None = None
) -> Iterator[duckdb.DuckDBPyConnection]:
    """An in-memory DuckDB connection with the dataset's views (module docstring), after the
    dataset passed `open_intact`; with ``sql``, only the views that query names (so a query on
    ``sessions`` never lists ``tables/steps/``: on object storage a listing is the slow part)."""
    ds = open_intact(root)
    base = ds.path.resolve()
    con = duckdb.connect(":memory:")
    try:
        con.execute(f"SET allowed_directories = [{_literal(str(base) + os.sep)}]")
        con.execute("SET enable_external_access = false")
        wanted = None if sql is None else _table_names(con, sql)
        sources = {
            view: f"read_parquet({_literal(str(base / rel))})"
            for view, rel in ROW_TABLES.items()
            if rel in ds.manifest.files
        }
        if count_under(ds.manifest.files, STEPS_DIR + "/"):
            sources["steps"] = f"read_parquet({_literal(str(base / STEPS_DIR / '*.parquet'))})"
        if not ds.manifest.legacy:
            sources["files"] = (
                "(SELECT path, session_id, bytes, lower(hex(sha256)) AS sha256 FROM "
                f"read_parquet({_literal(str(base / FILE_TABLE))}) WHERE path IS NOT NULL)"
            )
        for view, rel in FEEDBACK_ROW_TABLES.items():
            if rel in ds.manifest.files:
                sources[view] = f"read_parquet({_literal(str(base / rel))})"
            elif wanted is None or view in wanted:  # no feedback of this kind: no rows
                con.register(view, ds.feedback_table(view))
        for view, source in sources.items():
            if wanted is None or view in wanted:
                if view == "steps":
                    _check_steps_listing(ds.path, ds.manifest.files)
                _view(con, view, source)
        con.execute("SET lock_configuration = true")
        yield con
    finally:
        con.close()


def run_query(root: str | os.PathLike[str], sql: str) -> pa.Table:
    """The result of one read-only SELECT over the dataset's views, as an Arrow table."""
    with connect(root, sql) as con:
        check_select(con, sql)
        try:
            result = con.sql(sql).to_arrow_table()
        except duckdb.Error as err:
            raise DatasetError(f"query failed: {_one_line(str(err))}") from err
    return result


def _check_steps_listing(root: Path, files: Mapping[str, FileEntry]) -> None:
    """Raise DatasetError unless ``tables/steps/`` holds as many tables as the manifest lists
    there (one listing: the `steps` view reads every table the glob finds, so a missing one
    would silently drop a session)."""
    on_disk = sum(1 for p in (root / STEPS_DIR).glob("*.parquet") if p.is_file())
    listed = count_under(files, STEPS_DIR + "/")
    if on_disk != listed:
        raise DatasetError(
            f"{root / STEPS_DIR}: {on_disk} steps tables, {MANIFEST_NAME} lists {listed} "
            f"(run `phri dataset verify {root}`)"
        )


def _table_names(con: duckdb.DuckDBPyConnection, sql: str) -> set[str]:
    """The (lower-case) table names ``sql`` mentions; everything when it does not parse
    (`check_select` then reports the parse error)."""
    try:
        return {name.lower() for name in con.get_table_names(sql)}
    except duckdb.Error:
        return {*ROW_TABLES, *FEEDBACK_ROW_TABLES, "steps", "files"}


def check_select(con: duckdb.DuckDBPyConnection, sql: str) -> None:
    """Raise DatasetError unless ``sql`` is exactly one SELECT statement."""
    try:
        statements = con.extract_statements(sql)
    except duckdb.Error as err:
        raise DatasetError(f"query does not parse: {_one_line(str(err))}") from err
    if len(statements) != 1:
        raise DatasetError(f"give exactly one SELECT statement, got {len(statements)}")
    kind = statements[0].type
    if kind != duckdb.StatementType.SELECT:
        raise DatasetError(f"only SELECT queries are allowed (read-only), got {kind.name}")


def format_table(table: pa.Table, limit: int = 100) -> str:
    """Aligned text of the first ``limit`` rows (floats to 6 significant digits, lists inline)."""
    names = table.column_names
    shown = table.slice(0, max(0, min(limit, table.num_rows))).to_pylist()  # no int64 overflow
    cells = [[_cell(row[n]) for n in names] for row in shown]
    head, *body = aligned_lines([names, *cells])
    widths = [max([len(n), *(len(r[i]) for r in cells)]) for i, n in enumerate(names)]
    lines = [head, "  ".join("-" * w for w in widths), *body]
    more = table.num_rows - len(shown)
    lines.append(f"({table.num_rows} rows{f', first {limit} shown' if more > 0 else ''})")
    return "\n".join(lines)


def aligned_lines(rows: Sequence[Sequence[Any]], *, right: bool = False) -> list[str]:
    """Rows of cells (the first row is the header) as lines of columns two spaces apart, each
    column as wide as its widest cell; left-aligned (trailing blanks cut) or right-aligned."""
    text = [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in text) for i in range(len(text[0]))] if text else []
    pad = str.rjust if right else str.ljust
    return ["  ".join(pad(c, w) for c, w in zip(r, widths, strict=True)).rstrip() for r in text]


def csv_rows(table: pa.Table) -> Iterator[list[str]]:
    """Header, then every row as strings (lists and structs as JSON)."""
    import json

    yield list(table.column_names)
    for batch in table.to_batches():
        for row in batch.to_pylist():
            yield [
                "" if v is None else json.dumps(v) if isinstance(v, list | dict) else str(v)
                for v in row.values()
            ]


def _view(con: duckdb.DuckDBPyConnection, name: str, source: str) -> None:
    try:
        con.execute(f'CREATE VIEW "{name}" AS SELECT * FROM {source}')
    except duckdb.Error as err:
        raise DatasetError(f"table {name!r} cannot be read: {_one_line(str(err))}") from err


def _literal(text: str) -> str:
    return "'" + text.replace("'", "''") + "'"


def _cell(value: Any) -> str:
    if value is None:
        return "NULL"
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, list):
        return "[" + ", ".join(_cell(v) for v in value) + "]"
    return str(value)


def _one_line(text: str) -> str:
    return " ".join(text.split())
