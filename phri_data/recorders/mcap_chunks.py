"""MCAP record plumbing below `SessionMcapWriter`: the file preamble, record templates, the
pending chunk and the summary section.

`file_preamble` serialises everything before the first chunk (magic, Header, every Schema, the
Channels of the `TOPICS` it is given ids of, Metadata "session", Attachment "config.json").
`RecordTemplate` is the Message record of one fixed-layout channel, patched column-wise.
`PendingChunk` collects already-serialised Message records (as byte pieces) with their
MessageIndex entries and time range; `encode` turns them into a zstd Chunk record followed by
its MessageIndex records.
`summary_section` builds everything after DataEnd: Schemas, Channels, Statistics,
ChunkIndexes, AttachmentIndexes, MetadataIndexes, SummaryOffsets, Footer (with its CRC) and the
closing magic (MCAP spec v0).
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    Footer,
    Header,
    McapRecord,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from numpy.typing import ArrayLike, NDArray

from phri_data.schema import cdr
from phri_data.schema.ros2_types import SCHEMAS
from phri_data.schema.topics import TOPICS, schema_names

MAGIC = b"\x89MCAP0\r\n"
CHUNK_TARGET_BYTES = 1 << 20
"""Uncompressed chunk size (1 MiB) at which a chunk is cut."""
MESSAGE_HEAD = struct.Struct("<BQHIQQ")
"""Message record head: opcode, record length, channel, sequence, log time, publish time."""
CHUNK_HEAD = struct.Struct("<BQQQQII4sQ")
"""Chunk record head (zstd): opcode, record length, start/end time, uncompressed size and CRC,
compression name length and name, compressed size."""
INDEX_HEAD = struct.Struct("<BQHI")
"""MessageIndex record head: opcode, record length, channel, entries' byte length."""


@dataclass(frozen=True)
class Preamble:
    """The bytes before the first chunk and the records the summary repeats or indexes."""

    data: bytes
    schemas: list[Schema]
    channels: list[Channel]
    metadata_index: MetadataIndex
    attachment_index: AttachmentIndex


def file_preamble(
    channel_ids: Mapping[str, int], metadata: Mapping[str, str], config_json: bytes, library: str
) -> Preamble:
    """Magic, Header (profile ros2), Schemas, the Channels of the topics in ``channel_ids``
    (outside chunks, so a truncated file still describes its channels; the writer adds the
    deferred ones later), Metadata "session" and Attachment "config.json"."""
    schemas = [
        Schema(id=i + 1, name=n, encoding="ros2msg", data=SCHEMAS[n].encode())
        for i, n in enumerate(schema_names())
    ]
    schema_id = {sc.name: sc.id for sc in schemas}
    channels = [
        Channel(
            id=channel_ids[t.name],
            topic=t.name,
            message_encoding=t.message_encoding,
            metadata={},
            schema_id=schema_id[t.schema_name],
        )
        for t in TOPICS
        if t.name in channel_ids
    ]
    head = MAGIC + serialise(Header(profile="ros2", library=library), *schemas, *channels)
    meta = serialise(Metadata(name="session", metadata=dict(metadata)))
    att = Attachment(
        create_time=0,
        log_time=0,
        name="config.json",
        media_type="application/json",
        data=config_json,
    )
    att_data = serialise(att)
    return Preamble(
        data=head + meta + att_data,
        schemas=schemas,
        channels=channels,
        metadata_index=MetadataIndex(offset=len(head), length=len(meta), name="session"),
        attachment_index=AttachmentIndex(
            offset=len(head) + len(meta),
            length=len(att_data),
            log_time=0,
            create_time=0,
            data_size=len(att.data),
            name=att.name,
            media_type=att.media_type,
        ),
    )


class RecordTemplate:
    """Message records of one channel with a fixed-layout payload, at ``column`` of a row."""

    def __init__(self, channel: int, layout: cdr.FixedLayout, column: int) -> None:
        self.channel, self.layout, self.column = channel, layout, column
        self.template = MESSAGE_HEAD.pack(Opcode.MESSAGE, 22 + layout.size, channel, 0, 0, 0)
        self.template += layout.template

    def patch(
        self,
        rows: NDArray[np.uint8],
        seq0: int,
        t_ns: NDArray[np.int64],
        values: Mapping[str, ArrayLike],
    ) -> None:
        """Fill sequence (per-channel count), log/publish time (= t_ns) and the payload slots."""
        c = self.column
        rows[:, c + 11 : c + 15].view("<u4")[:, 0] = (seq0 + np.arange(len(rows))) & 0xFFFFFFFF
        times = rows[:, c + 15 : c + 31].view("<u8")
        times[:, 0] = times[:, 1] = t_ns
        self.layout.patch(rows, c + MESSAGE_HEAD.size, values)


class PendingChunk:
    """Message records not yet written, with their index entries (offsets into the chunk)."""

    def __init__(self) -> None:
        self.pieces: list[bytes | memoryview] = []
        self.size = 0
        self._index: dict[int, list[NDArray[np.uint64]]] = {}
        self.t_min, self.t_max = 2**63, 0

    def __bool__(self) -> bool:
        return bool(self.pieces)

    def index(self, channel: int, t_ns: NDArray[np.int64], offsets: NDArray[np.integer]) -> None:
        """Index entries for records at ``size + offsets`` (bytes into the pending data), log
        times ``t_ns``; widens the chunk's time range to cover exactly the indexed messages."""
        if t_ns.size:
            self.t_min = min(self.t_min, int(t_ns.min()))
            self.t_max = max(self.t_max, int(t_ns.max()))
        entries = np.empty((t_ns.size, 2), dtype="<u8")
        entries[:, 0], entries[:, 1] = t_ns, self.size + offsets
        self._index.setdefault(channel, []).append(entries)

    def append(self, *pieces: bytes | memoryview) -> None:
        """Append serialised records (after indexing them)."""
        self.pieces += pieces
        self.size += sum(p.nbytes if isinstance(p, memoryview) else len(p) for p in pieces)

    def encode(
        self, compressor: zstandard.ZstdCompressor, position: int
    ) -> tuple[bytes, ChunkIndex]:
        """(Chunk record + its MessageIndex records, ChunkIndex) for a chunk starting at
        file offset ``position``. One copy of the compressed data (a single join)."""
        data = b"".join(self.pieces)
        comp = compressor.compress(data)
        size, n = len(data), len(comp)
        head = CHUNK_HEAD.pack(
            Opcode.CHUNK, 44 + n, self.t_min, self.t_max, size, zlib.crc32(data), 4, b"zstd", n
        )
        chunk_length = len(head) + n
        parts: list[bytes | memoryview] = [head, comp]
        offsets, at = {}, position + chunk_length
        for ch in sorted(self._index):
            entries = np.concatenate(self._index[ch]).data
            offsets[ch] = at
            parts += (
                INDEX_HEAD.pack(Opcode.MESSAGE_INDEX, 6 + entries.nbytes, ch, entries.nbytes),
                entries,
            )
            at += INDEX_HEAD.size + entries.nbytes
        record = ChunkIndex(
            message_start_time=self.t_min,
            message_end_time=self.t_max,
            chunk_start_offset=position,
            chunk_length=chunk_length,
            message_index_offsets=offsets,
            message_index_length=at - position - chunk_length,
            compression="zstd",
            compressed_size=n,
            uncompressed_size=size,
        )
        return b"".join(parts), record


def summary_section(
    start: int,
    schemas: Sequence[Schema],
    channels: Sequence[Channel],
    counts: Mapping[int, int],
    chunks: Sequence[ChunkIndex],
    attachments: Sequence[AttachmentIndex],
    metadata: Sequence[MetadataIndex],
) -> bytes:
    """Summary section starting at file offset ``start``, Footer and closing magic."""
    nonzero = {ch: c for ch, c in sorted(counts.items()) if c}
    stats = Statistics(
        message_count=sum(nonzero.values()),
        schema_count=len(schemas),
        channel_count=len(channels),
        attachment_count=len(attachments),
        metadata_count=len(metadata),
        chunk_count=len(chunks),
        message_start_time=min((c.message_start_time for c in chunks), default=0),
        message_end_time=max((c.message_end_time for c in chunks), default=0),
        channel_message_counts=nonzero,
    )
    groups: list[tuple[int, Sequence[McapRecord]]] = [
        (Opcode.SCHEMA, schemas),
        (Opcode.CHANNEL, channels),
        (Opcode.STATISTICS, [stats]),
        (Opcode.CHUNK_INDEX, chunks),
        (Opcode.ATTACHMENT_INDEX, attachments),
        (Opcode.METADATA_INDEX, metadata),
    ]
    summary, offsets = b"", []
    for opcode, recs in groups:
        group = serialise(*recs)
        offsets.append(SummaryOffset(opcode, start + len(summary), len(group)))
        summary += group
    offset_start = start + len(summary)
    summary += serialise(*offsets)
    crc = zlib.crc32(
        struct.pack("<BQQQ", Opcode.FOOTER, 20, start, offset_start), zlib.crc32(summary)
    )
    footer = Footer(summary_start=start, summary_offset_start=offset_start, summary_crc=crc)
    return summary + serialise(footer) + MAGIC


def serialise(*recs: McapRecord) -> bytes:
    """MCAP records serialised by mcap's own encoders (everything but messages and chunks)."""
    b = RecordBuilder()
    for rec in recs:
        rec.write(b)
    return bytes(b.end())  # type: ignore[no-untyped-call]
