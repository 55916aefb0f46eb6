"""Structural check of one MCAP file (what `phri dataset verify` asks of every session file).

`check_mcap` reads the summary with the ``mcap`` library's `SeekingReader` and then checks,
without decoding a single message payload:

* the opening and closing magic, the Header (and its profile), the Footer and the summary CRC;
* every chunk listed in the summary: its record is where the ChunkIndex says, it decompresses to
  the recorded size and its CRC-32 matches (a flipped bit anywhere in the data is found);
* every MessageIndex of every chunk: each entry points at a Message record of that channel with
  that log time; per-channel counts agree with the Statistics record;
* channels and schema names against an expected topic table (e.g. DESIGN.md §9's `TOPICS`);
* the Metadata records (returned, for session checks) and the attachments' CRCs.

Problems are returned as one-line strings (no exception for a bad file); the function raises
only `DatasetError`, and only for a buffer it cannot even index. Independent of the dataset
layout: usable on any MCAP.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Attachment, Chunk, ChunkIndex, Footer, Header, Metadata
from mcap.summary import Summary

from phri_data.datasets.mcapfile.records import (
    FOOTER_BYTES,
    MAGIC,
    Buffer,
    BufferStream,
    chunk_data,
    guard,
    parse_as,
    span_at,
)
from phri_data.errors import DatasetError

_INDEX_HEAD = struct.Struct("<HI")
_HEAD_BYTES = np.array([0, 9, 10, *range(15, 23)])
"""Bytes of a Message record checked against its index: opcode, channel id, log time."""
_REPAIR_HINT = "`phri dataset repair` rebuilds it from its readable chunks"


@dataclass
class McapCheck:
    """What `check_mcap` found. ``message_counts`` are per topic, from the message indexes."""

    problems: list[str] = field(default_factory=list)
    profile: str = ""
    topics: dict[str, str] = field(default_factory=dict)
    message_counts: dict[str, int] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: tuple[str, ...] = ()
    chunks: int = 0
    has_summary: bool = False

    @property
    def ok(self) -> bool:
        """True when no problem was found."""
        return not self.problems


def check_mcap(
    buf: Buffer,
    where: str,
    expected_topics: Mapping[str, str] | None = None,
    profile: str | None = None,
) -> McapCheck:
    """Check the MCAP held in ``buf`` (``where`` names it in messages); see the module docstring.

    ``expected_topics`` maps topic -> schema name; missing, extra or differently typed channels
    are problems. ``profile``: the Header profile required (e.g. "ros2"), None for any.
    """
    out = McapCheck()
    n = len(buf)
    if n < len(MAGIC) or bytes(buf[: len(MAGIC)]) != MAGIC:
        out.problems.append(f"not an MCAP file ({n} bytes, no MCAP magic at the start)")
        return out
    _check_header(buf, where, profile, out)
    if n < 2 * len(MAGIC) + FOOTER_BYTES or bytes(buf[n - len(MAGIC) :]) != MAGIC:
        out.problems.append(
            f"truncated: {n} bytes and no closing magic (a crashed recording?); {_REPAIR_HINT}"
        )
        return out
    summary = _summary(buf, where, out)
    if summary is None:
        return out
    out.has_summary = True
    channels = summary.channels
    out.topics = {
        ch.topic: (summary.schemas[ch.schema_id].name if ch.schema_id in summary.schemas else "")
        for ch in channels.values()
    }
    if expected_topics is not None:
        _check_topics(out.topics, expected_topics, out)
    counts = dict.fromkeys(channels, 0)
    bad_chunks = 0
    for ci in summary.chunk_indexes:
        try:
            for ch, k in _check_chunk(buf, where, ci.chunk_start_offset, ci).items():
                counts[ch] = counts.get(ch, 0) + k
        except DatasetError as err:
            bad_chunks += 1
            out.problems.append(str(err).removeprefix(f"{where}: "))
    out.chunks = len(summary.chunk_indexes)
    out.message_counts = {
        (channels[ch].topic if ch in channels else f"channel {ch}"): k for ch, k in counts.items()
    }
    stats = summary.statistics
    if stats is None:
        out.problems.append("summary has no Statistics record")
    else:
        if stats.chunk_count != len(summary.chunk_indexes):
            out.problems.append(
                f"Statistics says {stats.chunk_count} chunks, the summary indexes "
                f"{len(summary.chunk_indexes)}"
            )
        for ch in sorted(set(counts) | set(stats.channel_message_counts)) if not bad_chunks else ():
            said, found = stats.channel_message_counts.get(ch, 0), counts.get(ch, 0)
            if said != found:
                topic = channels[ch].topic if ch in channels else f"channel {ch}"
                out.problems.append(
                    f"{topic}: Statistics says {said} messages, the message indexes hold {found}"
                )
    _check_metadata_and_attachments(buf, where, summary, out)
    return out


def _check_header(buf: Buffer, where: str, profile: str | None, out: McapCheck) -> None:
    span = span_at(buf, len(MAGIC))
    if span is None or span.opcode != Opcode.HEADER:
        out.problems.append("no Header record after the magic")
        return
    try:
        header = parse_as(buf, span, where, Header)
    except DatasetError as err:
        out.problems.append(f"unreadable Header: {err}")
        return
    out.profile = header.profile
    if profile is not None and header.profile != profile:
        out.problems.append(f"Header profile is {header.profile!r}, expected {profile!r}")


def _summary(buf: Buffer, where: str, out: McapCheck) -> Summary | None:
    n = len(buf)
    span = span_at(buf, n - len(MAGIC) - FOOTER_BYTES)
    if span is None or span.opcode != Opcode.FOOTER or span.length != FOOTER_BYTES - 9:
        out.problems.append(f"no Footer record before the closing magic; {_REPAIR_HINT}")
        return None
    try:
        footer = parse_as(buf, span, where, Footer)
    except DatasetError as err:
        out.problems.append(f"unreadable Footer: {err}")
        return None
    if footer.summary_start == 0:
        out.problems.append("no summary section (unindexed file)")
        return None
    if not len(MAGIC) < footer.summary_start <= span.offset:
        out.problems.append(f"Footer points at summary byte {footer.summary_start}, outside")
        return None
    crc_end = n - len(MAGIC) - 4
    if footer.summary_crc and zlib.crc32(buf[footer.summary_start : crc_end]) != footer.summary_crc:
        out.problems.append("summary CRC mismatch (summary section corrupted)")
        return None
    try:
        with guard(f"{where}: summary"):
            summary = SeekingReader(io.BufferedReader(BufferStream(buf))).get_summary()
    except DatasetError as err:
        out.problems.append(str(err).removeprefix(f"{where}: "))
        return None
    if summary is None:
        out.problems.append("no summary section (unindexed file)")
    return summary


def _check_topics(found: Mapping[str, str], expected: Mapping[str, str], out: McapCheck) -> None:
    for topic, schema in expected.items():
        if topic not in found:
            out.problems.append(f"channel {topic} ({schema}) is missing")
        elif found[topic] != schema:
            out.problems.append(f"channel {topic} has schema {found[topic]!r}, expected {schema!r}")
    extra = sorted(set(found) - set(expected))
    if extra:
        out.problems.append(f"unexpected channels {extra}")


def _check_chunk(buf: Buffer, where: str, offset: int, ci: ChunkIndex) -> dict[int, int]:
    """Messages per channel of the chunk at ``offset``; DatasetError naming the first problem."""
    length = ci.chunk_length
    label = f"chunk at byte {offset}"
    span = span_at(buf, offset)
    if span is None or span.opcode != Opcode.CHUNK or span.end - span.offset != length:
        raise DatasetError(f"{where}: {label}: no chunk record of {length} bytes there")
    chunk = parse_as(buf, span, where, Chunk)
    data = chunk_data(chunk, f"{where}: {label}")
    counts: dict[int, int] = {}
    parts, channels = [], []
    for ch, index_offset in ci.message_index_offsets.items():
        entries = _message_index(buf, where, index_offset, ch)
        parts.append(entries)
        channels.append(np.full(len(entries), ch, np.uint16))
        counts[ch] = len(entries)
    if not parts:
        return counts
    entries = np.concatenate(parts)
    offs = entries[:, 1]
    if offs.size and int(offs.max()) + 31 > len(data):
        raise DatasetError(f"{where}: {label}: a message index points outside the chunk")
    # opcode (1 byte), channel id (bytes 9-10) and log time (bytes 15-22) of every indexed record
    head = np.frombuffer(data, np.uint8)[offs.astype(np.int64)[:, None] + _HEAD_BYTES]
    ok = head[:, 0] == Opcode.MESSAGE
    ok &= head[:, 1:3].copy().view("<u2")[:, 0] == np.concatenate(channels)
    ok &= head[:, 3:11].copy().view("<u8")[:, 0] == entries[:, 0]
    if not ok.all():
        ch = int(np.concatenate(channels)[int(np.argmin(ok))])
        raise DatasetError(
            f"{where}: {label}: message index of channel {ch} does not match the chunk"
        )
    return counts


def _message_index(buf: Buffer, where: str, offset: int, channel: int) -> np.ndarray:
    """(K, 2) uint64 [log time, offset in chunk] entries of the MessageIndex at ``offset``."""
    span = span_at(buf, offset)
    if span is None or span.opcode != Opcode.MESSAGE_INDEX or span.length < _INDEX_HEAD.size:
        raise DatasetError(f"{where}: no message index record at byte {offset}")
    ch, size = _INDEX_HEAD.unpack_from(buf, span.body)
    if ch != channel or size % 16 or _INDEX_HEAD.size + size != span.length:
        raise DatasetError(f"{where}: message index at byte {offset} is malformed")
    start = span.body + _INDEX_HEAD.size
    return np.frombuffer(buf, dtype="<u8", count=size // 8, offset=start).reshape(-1, 2)


def _check_metadata_and_attachments(
    buf: Buffer, where: str, summary: Summary, out: McapCheck
) -> None:
    for mi in summary.metadata_indexes:
        span = span_at(buf, mi.offset)
        if span is None or span.opcode != Opcode.METADATA:
            out.problems.append(f"metadata {mi.name!r}: no Metadata record at byte {mi.offset}")
            continue
        try:
            record = parse_as(buf, span, where, Metadata)
        except DatasetError as err:
            out.problems.append(f"metadata {mi.name!r}: {err}")
            continue
        out.metadata[record.name] = dict(record.metadata)
    names = []
    for ai in summary.attachment_indexes:
        span = span_at(buf, ai.offset)
        if span is None or span.opcode != Opcode.ATTACHMENT or span.length < 4:
            out.problems.append(f"attachment {ai.name!r}: no Attachment record at byte {ai.offset}")
            continue
        try:
            attachment = parse_as(buf, span, where, Attachment)
        except DatasetError as err:
            out.problems.append(f"attachment {ai.name!r}: {err}")
            continue
        (crc,) = struct.unpack_from("<I", buf, span.end - 4)
        if crc and zlib.crc32(buf[span.body : span.end - 4]) != crc:
            out.problems.append(f"attachment {ai.name!r}: CRC mismatch")
            continue
        names.append(attachment.name)
    out.attachments = tuple(names)
