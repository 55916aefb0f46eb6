"""The one time axis of a `phri view` recording: session time as a Rerun *duration* timeline.

A session's clock is the MCAP log time, int64 ns since the session start (sim time for a
recorded session, the study's path start for an imported one). Rerun's MCAP importer would log
it as a timestamp (shown from 1970-01-01) on three timelines (log time, publish time, header
stamp). Here the file is read with ``timeline_type="duration_ns"`` and every temporal chunk is
rewritten (`retime_chunk`) to carry the log time as `TIMELINE` only; a publish-time or
header-stamp column that differs from the log time is kept (also a duration), one equal to it
is dropped. The layers use the same timeline (`time_column`), so the arm, the plots and an
evaluation's θ̂ share one axis in seconds.

A campaign view (`phri_data.viz.campaign`) puts several sessions on that one axis: each is read
with an ``offset_ns`` (int64 ns) added to every index column, so no float ever touches a time.
"""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Final

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.chunk import Chunk, McapReader

from phri_data.viz.streams import I64

TIMELINE: Final = "session_time"
"""Duration timeline: session time since the session start (the MCAP log time)."""
LOG_TIME: Final = "message_log_time"
"""The index Rerun's MCAP reader gives the log time, renamed to `TIMELINE`."""
_KIND: Final = b"rerun:kind"
_INDEX_NAME: Final = b"rerun:index_name"


def time_column(t_ns: I64) -> rr.TimeColumn:
    """`TIMELINE` at session times ``t_ns`` (int64 ns since the session start)."""
    return rr.TimeColumn(TIMELINE, duration=np.asarray(t_ns, dtype=np.int64).astype("m8[ns]"))


def retime_chunk(chunk: Chunk, offset_ns: int = 0) -> Chunk:
    """``chunk`` with its log-time index renamed to `TIMELINE` and the indexes equal to it
    dropped (static chunks and chunks without a log time are returned unchanged); a nonzero
    ``offset_ns`` (ns) is added to every time index that is kept (not to a sequence)."""
    if chunk.is_static:
        return chunk
    batch = chunk.to_record_batch()
    if LOG_TIME not in batch.schema.names:
        return chunk
    log_time = batch.column(LOG_TIME)
    fields, columns = [], []
    for field, column in zip(batch.schema, batch.columns, strict=True):
        meta = dict(field.metadata or {})
        if meta.get(_KIND) == b"index":
            if field.name == LOG_TIME:
                meta[_INDEX_NAME] = TIMELINE.encode()
                field = pa.field(TIMELINE, field.type, field.nullable, meta)
            elif column.equals(log_time):
                continue
            if offset_ns and pa.types.is_temporal(field.type):
                column = _shifted(column, offset_ns)
        fields.append(field)
        columns.append(column)
    schema = pa.schema(fields, metadata=batch.schema.metadata)
    (out,) = Chunk.from_record_batch(pa.RecordBatch.from_arrays(columns, schema=schema))
    return out


def send_mcap(rec: rr.RecordingStream, path: Path, offset_ns: int = 0) -> None:
    """Everything Rerun's MCAP importer makes of ``path`` (the arm from /robot_description
    and /tf, EE pose, joint plots, ...) on `TIMELINE`, each time plus ``offset_ns`` (ns);
    blocks until it is all queued."""
    retime = functools.partial(retime_chunk, offset_ns=offset_ns)
    rec.send_chunks(McapReader(path, timeline_type="duration_ns").stream().map(retime))


def _shifted(column: pa.Array, offset_ns: int) -> pa.Array:
    """A duration or timestamp index column plus ``offset_ns`` ns (of the same type)."""
    import pyarrow.compute as pc  # a campaign's offsets only: 0.05 s to import

    return pc.add(column, pa.scalar(offset_ns, pa.duration("ns"))).cast(column.type)
