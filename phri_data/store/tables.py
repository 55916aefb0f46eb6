"""Parquet tables of a dataset (docs/format.md), written atomically and byte-deterministically.

* ``tables/steps/<session_id>.parquet``: one row per 1 kHz sample, columns from `StepBlock`
  (`STEPS_SCHEMA`: session_id string, t_ns int64 ns, fixed_size_list<double>[7] joints,
  [3] EE position, [4] EE quaternion xyzw, [6] wrench).
* ``tables/corrections.parquet``: one row per `CorrectionRecord` (+ session_id).
* ``tables/plans.parquet``: one row per `PlanRecord` (+ session_id): waypoints
  list<fixed_size_list<double>[7]>, theta list<double>.
* ``tables/sessions.parquet``: one row per session, schema given by the caller.

Determinism: tables are built from Arrow arrays (never pandas, so no pandas metadata), written
with zstd, a fixed row-group size and no timestamps; the Arrow schema is stored in the file so
fixed-size lists read back as such. Every file is written through `atomic_path` (temp name,
fsync, rename, fsync dir). The readers return numpy arrays / records again.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import re
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final, TypeVar

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from phri_data.errors import DatasetError, SchemaError
from phri_data.faults import NO_FAULTS, Faults
from phri_data.schema.records import (
    SHAPE_KEY,
    CorrectionRecord,
    PlanRecord,
    StepBlock,
    check_arrays,
)
from phri_data.schema.topics import arrow_schema
from phri_data.store.atomic import atomic_path

SESSION_ID: Final = ("session_id", pa.string())
STEPS_SCHEMA: Final = arrow_schema(StepBlock, [SESSION_ID])
CORRECTIONS_SCHEMA: Final = arrow_schema(CorrectionRecord, [SESSION_ID])
PLANS_SCHEMA: Final = arrow_schema(PlanRecord, [SESSION_ID])
ROW_GROUP_ROWS: Final = 65_536
"""Rows per Parquet row group (fixed, so files do not depend on writer defaults)."""
_SESSION_ID_RE: Final = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")

R = TypeVar("R")


def check_session_id(session_id: str) -> str:
    """A session id usable as a file name: [A-Za-z0-9][A-Za-z0-9_.-]*, no '..'."""
    if not _SESSION_ID_RE.match(session_id) or ".." in session_id:
        raise DatasetError(f"session_id {session_id!r} is not a valid file name stem")
    return session_id


def steps_table_path(dataset_dir: str | os.PathLike[str], session_id: str) -> Path:
    """``<dataset_dir>/tables/steps/<session_id>.parquet``."""
    return Path(dataset_dir) / "tables" / "steps" / f"{check_session_id(session_id)}.parquet"


def parquet_bytes(table: pa.Table) -> pa.Buffer:
    """``table`` encoded as a Parquet file with this module's fixed options, in memory.

    zstd level 1; dictionary encoding only for string columns (on float columns it costs 5x
    the write time and makes the files larger). The steps table (`STEPS_SCHEMA`) stores its
    float64 columns BYTE_STREAM_SPLIT (the bytes of each value's significance grouped before
    compression: 1 kHz samples of smooth signals compress to ~2/3 of the size, at a slightly
    lower cost; every Parquet reader of the last years decodes it)."""
    strings = [f.name for f in table.schema if pa.types.is_string(f.type)]
    split = _float_leaves(table.schema) if table.schema.equals(STEPS_SCHEMA) else False
    sink = pa.BufferOutputStream()
    pq.write_table(
        table.replace_schema_metadata(None),
        sink,
        compression="zstd",
        compression_level=1,
        use_dictionary=strings,
        use_byte_stream_split=split,
        row_group_size=ROW_GROUP_ROWS,
        write_statistics=True,
    )
    return sink.getvalue()


def write_parquet(
    path: str | os.PathLike[str], table: pa.Table, faults: Faults = NO_FAULTS
) -> Path:
    """Write ``table`` atomically (creating its directory) as `parquet_bytes` encodes it.
    ``faults``: see `atomic_path`."""
    write_parquet_sha256(path, table, faults)
    return Path(path)


def write_parquet_sha256(
    path: str | os.PathLike[str], table: pa.Table, faults: Faults = NO_FAULTS
) -> str:
    """`write_parquet`, returning the hex sha256 of the file (hashed in memory, not re-read)."""
    with atomic_path(path, make_parents=True, faults=faults) as tmp:
        data = parquet_bytes(table)
        with tmp.open("wb") as f:
            f.write(data)
    return hashlib.sha256(data).hexdigest()


def read_parquet(path: str | os.PathLike[str], schema: pa.Schema | None = None) -> pa.Table:
    """Read a table; DatasetError naming the file if it is missing, corrupt or lacks columns."""
    p = Path(path)
    if not p.is_file():
        raise DatasetError(f"{p}: table not found")
    try:
        table = pq.read_table(p)
    except (pa.ArrowException, OSError) as err:
        raise DatasetError(f"{p}: not a readable Parquet file: {err}") from err
    if schema is not None:
        missing = [f.name for f in schema if f.name not in table.column_names]
        if missing:
            raise DatasetError(f"{p}: missing columns {missing}")
    return table


# --------------------------------------------------------------------------- steps


def steps_table(session_id: str, blocks: Sequence[StepBlock]) -> pa.Table:
    """The steps table of one session: every block's rows, in order (t_ns strictly rising).

    A session recorded by the loop is one block: its arrays become the columns as they are."""
    check_session_id(session_id)
    for block in blocks:
        check_arrays(block, f"steps of {session_id}")
    n = sum(len(b) for b in blocks)
    columns: list[pa.Array] = [pa.repeat(pa.scalar(session_id, pa.string()), n)]
    for field in STEPS_SCHEMA:
        if field.name == "session_id":
            continue
        parts = [np.asarray(getattr(b, field.name)) for b in blocks]
        if len(parts) == 1:
            values = parts[0]
        else:
            values = np.concatenate(parts) if parts else np.empty((0, *_width(field.type)))
        if field.name == "t_ns" and n > 1 and not (np.diff(values) > 0).all():
            raise SchemaError(f"steps of {session_id}: t_ns must increase strictly across blocks")
        columns.append(_to_arrow(values, field.type))
    return pa.Table.from_arrays(columns, schema=STEPS_SCHEMA)


def write_steps_table(
    path: str | os.PathLike[str],
    session_id: str,
    blocks: Sequence[StepBlock],
    faults: Faults = NO_FAULTS,
) -> Path:
    """Write ``tables/steps/<session_id>.parquet`` (one row per 1 kHz sample) atomically."""
    return write_parquet(path, steps_table(session_id, blocks), faults)


def read_steps_table(path: str | os.PathLike[str]) -> tuple[str, StepBlock]:
    """(session_id, all samples as one StepBlock) of a steps table."""
    table = read_parquet(path, STEPS_SCHEMA)
    ids = table.column("session_id").unique().to_pylist()
    if len(ids) > 1:
        raise DatasetError(f"{path}: steps table holds several sessions {ids[:5]}")
    values = {
        f.name: _to_numpy(table.column(f.name), f.type)
        for f in STEPS_SCHEMA
        if f.name != "session_id"
    }
    return (ids[0] if ids else ""), StepBlock(**values)


# --------------------------------------------------------------------------- row tables


def rows_from_records(session_id: str, records: Sequence[Any]) -> list[dict[str, Any]]:
    """Dict rows ``{"session_id": ..., **fields}`` of dataclass records (dict fields -> JSON)."""
    rows = []
    for rec in records:
        row: dict[str, Any] = {"session_id": check_session_id(session_id)}
        for f in dataclasses.fields(rec):
            v = getattr(rec, f.name)
            row[f.name] = json.dumps(v, sort_keys=True) if isinstance(v, dict) else v
        rows.append(row)
    return rows


def write_rows_table(
    path: str | os.PathLike[str],
    rows: Sequence[Mapping[str, Any]],
    schema: pa.Schema,
    faults: Faults = NO_FAULTS,
) -> Path:
    """Write dict rows with ``schema`` atomically (sessions/corrections/plans tables).

    numpy values are converted with ``tolist``; extra keys are an error, missing keys null.
    """
    names = set(schema.names)
    for i, row in enumerate(rows):
        extra = set(row) - names
        if extra:
            raise SchemaError(f"{path}: row {i} has columns not in the schema: {sorted(extra)}")
    data = {name: [_plain(row.get(name)) for row in rows] for name in schema.names}
    try:
        table = pa.Table.from_pydict(data, schema=schema)
    except (pa.ArrowException, TypeError, ValueError) as err:
        raise SchemaError(f"{path}: rows do not match the table schema: {err}") from err
    return write_parquet(path, table, faults)


def read_rows_table(path: str | os.PathLike[str]) -> list[dict[str, Any]]:
    """Rows of a table as dicts; numeric list columns become numpy arrays (float64 or int64),
    lists of strings stay lists."""
    table = read_parquet(path)
    cols = {}
    for f in table.schema:
        values = table.column(f.name).to_pylist()
        if _is_list(f.type) and not _is_string_list(f.type):
            dtype = _leaf_dtype(f.type)
            values = [None if v is None else np.asarray(v, dtype=dtype) for v in values]
        cols[f.name] = values
    return [{name: cols[name][i] for name in cols} for i in range(table.num_rows)]


def read_records(path: str | os.PathLike[str], cls: type[R]) -> list[tuple[str, R]]:
    """(session_id, record) pairs of a table written from ``cls`` records (e.g. PlanRecord)."""
    out = []
    fields = dataclasses.fields(cls)  # type: ignore[arg-type]
    hints = typing.get_type_hints(cls)
    for row in read_rows_table(path):
        kwargs: dict[str, Any] = {}
        for f in fields:
            if f.name not in row:
                raise DatasetError(f"{path}: column {f.name!r} of {cls.__name__} is missing")
            v = row[f.name]
            dims = f.metadata.get(SHAPE_KEY)
            if dims is not None and dims[0] is None:
                v = np.asarray(v).reshape(-1, *dims[1:])
            elif typing.get_origin(hints[f.name]) is dict:
                v = json.loads(v)
            kwargs[f.name] = v
        out.append((str(row["session_id"]), cls(**kwargs)))
    return out


# --------------------------------------------------------------------------- arrow <-> numpy


def _float_leaves(schema: pa.Schema) -> list[str]:
    """Parquet column paths (``name.list.element``…) of the float64 leaves of ``schema``."""
    out = []
    for f in schema:
        path, dtype = f.name, f.type
        while _is_list(dtype):
            path, dtype = f"{path}.list.element", dtype.value_type
        if pa.types.is_float64(dtype):
            out.append(path)
    return out


def _width(dtype: pa.DataType) -> tuple[int, ...]:
    dims = []
    while pa.types.is_fixed_size_list(dtype):
        dims.append(dtype.list_size)
        dtype = dtype.value_type
    return tuple(dims)


def _to_arrow(values: np.ndarray, dtype: pa.DataType) -> pa.Array:
    """(n, *widths) numpy -> a (nested) fixed_size_list array of ``dtype`` without copies."""
    dims = _width(dtype)
    leaf = dtype
    while pa.types.is_fixed_size_list(leaf):
        leaf = leaf.value_type
    arr: pa.Array = pa.array(np.ascontiguousarray(values).reshape(-1), leaf)
    for k in reversed(dims):
        arr = pa.FixedSizeListArray.from_arrays(arr, k)
    return arr


def _to_numpy(column: pa.ChunkedArray, dtype: pa.DataType) -> np.ndarray:
    arr = column.combine_chunks()
    dims = _width(dtype)
    for _ in dims:
        arr = arr.flatten()
    return np.asarray(arr.to_numpy(zero_copy_only=False)).reshape(-1, *dims)


def _is_list(dtype: pa.DataType) -> bool:
    return bool(pa.types.is_list(dtype) or pa.types.is_fixed_size_list(dtype))


def _is_string_list(dtype: pa.DataType) -> bool:
    while _is_list(dtype):
        dtype = dtype.value_type
    return bool(pa.types.is_string(dtype) or pa.types.is_large_string(dtype))


def _leaf_dtype(dtype: pa.DataType) -> type[np.generic]:
    while _is_list(dtype):
        dtype = dtype.value_type
    return np.int64 if pa.types.is_integer(dtype) else np.float64


def _plain(value: Any) -> Any:
    if isinstance(value, np.ndarray | np.generic):
        return value.tolist()
    return value
