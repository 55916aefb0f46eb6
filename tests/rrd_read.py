"""Read a saved .rrd back with rerun-sdk's chunk API (``rerun.chunk.RrdReader``)."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path

import numpy as np
import pyarrow as pa
from rerun.chunk import Chunk, RrdReader


def recording_chunks(rrd: Path) -> list[Chunk]:
    """Every chunk of the first recording store of ``rrd``."""
    return RrdReader(rrd).stream().to_chunks()


def blueprint_values(rrd: Path, component: str) -> list[object]:
    """Every value of ``component`` (e.g. ``TimePanelBlueprint:timeline``) in the blueprint."""
    reader = RrdReader(rrd)
    (store,) = reader.blueprints()
    out: list[object] = []
    for chunk in reader.stream(store=store):
        batch = chunk.to_record_batch()
        if component in batch.schema.names:
            for row in batch.column(component).to_pylist():
                out.extend(row if isinstance(row, list) else [row])
    return out


def index_types(chunks: list[Chunk]) -> dict[str, dict[str, pa.DataType]]:
    """{entity: {timeline: arrow type}} over the temporal chunks."""
    out: dict[str, dict[str, pa.DataType]] = defaultdict(dict)
    for chunk in chunks:
        if chunk.is_static:
            continue
        schema = chunk.to_record_batch().schema
        for name in chunk.timeline_names:
            out[chunk.entity_path][name] = schema.field(name).type
    return dict(out)


def timeline_range_s(chunks: list[Chunk], timeline: str) -> tuple[float, float]:
    """(first, last) time in s of ``timeline`` over every chunk that has it."""
    values = [
        _ns(chunk.to_record_batch().column(timeline))
        for chunk in chunks
        if not chunk.is_static and timeline in chunk.timeline_names
    ]
    joined = np.concatenate(values)
    return float(joined.min()) / 1e9, float(joined.max()) / 1e9


def series(
    chunks: list[Chunk], entity: str, component: str, timeline: str
) -> tuple[np.ndarray, list[object]]:
    """(times in ns (N,), values) of one temporal component, sorted by time."""
    times, values = [], []
    for chunk in chunks:
        if chunk.entity_path != entity or chunk.is_static:
            continue
        batch = chunk.to_record_batch()
        if component not in batch.schema.names:
            continue
        times.append(_ns(batch.column(timeline)))
        values.extend(batch.column(component).to_pylist())
    if not times:
        return np.zeros(0, np.int64), []
    t = np.concatenate(times)
    order = np.argsort(t, kind="stable")
    return t[order], [values[i] for i in order]


def _ns(column: pa.Array) -> np.ndarray:
    return np.asarray(column.cast(pa.int64()).to_numpy(zero_copy_only=False), dtype=np.int64)
