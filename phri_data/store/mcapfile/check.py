"""Structural check of one MCAP file (what `phri dataset verify` asks of every session file).

`check_mcap` reads the summary with the ``mcap`` library's `SeekingReader` and then checks,
without decoding a single message payload:

* the opening and closing magic, the Header (and its profile), the Footer and the summary CRC;
* every chunk listed in the summary: its record is where the ChunkIndex says, it decompresses to
  the recorded size and its CRC-32 matches (a flipped bit anywhere in the data is found);
* every MessageIndex of every chunk: each entry points at a Message record of that channel with
  that log time, every Message record of the chunk is listed exactly once and the indexes lie in
  the chunk's message index section; per-channel counts agree with the Statistics record;
* every chunk's message_start_time / message_end_time (ChunkIndex and Chunk record) are the
  first / last log time of the messages inside (what Foxglove's indexed reader insists on), and
  the Statistics record's time range is that of all chunks;
* channels and schema names against an expected topic table (e.g. `phri_data.schema.topics.TOPICS`);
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

from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Attachment, Footer, Header, Metadata
from mcap.summary import Summary

from phri_data.errors import DatasetError
from phri_data.store.mcapfile.chunk_check import check_chunk
from phri_data.store.mcapfile.records import (
    FOOTER_BYTES,
    MAGIC,
    Buffer,
    BufferStream,
    Span,
    guard,
    parse_as,
    span_at,
)

_REPAIR_HINT = "`phri dataset repair` rebuilds it from its readable chunks"


@dataclass
class McapCheck:
    """What `check_mcap` found. ``message_counts``: the Message records per topic inside the
    chunks (the message indexes' counts when those are exact)."""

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
    spans = []
    for ci in summary.chunk_indexes:
        try:
            chunk = check_chunk(buf, where, ci.chunk_start_offset, ci)
        except DatasetError as err:
            bad_chunks += 1
            out.problems.append(str(err).removeprefix(f"{where}: "))
            continue
        for ch, k in chunk.counts.items():
            counts[ch] = counts.get(ch, 0) + k
        spans += [chunk.span] if chunk.span else []
        out.problems += chunk.problems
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
        if spans and not bad_chunks:
            first, last = min(lo for lo, _ in spans), max(hi for _, hi in spans)
            if (stats.message_start_time, stats.message_end_time) != (first, last):
                out.problems.append(
                    f"Statistics says messages span log times {stats.message_start_time}.."
                    f"{stats.message_end_time} ns, the chunks hold {first}..{last} ns"
                )
        if not bad_chunks and stats.message_count != sum(counts.values()):
            out.problems.append(
                f"Statistics says {stats.message_count} messages, the message indexes hold "
                f"{sum(counts.values())}"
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
        if not attachment_crc_ok(buf, span, attachment):
            out.problems.append(f"attachment {ai.name!r}: CRC mismatch")
            continue
        names.append(attachment.name)
    out.attachments = tuple(names)


def attachment_crc_ok(buf: Buffer, span: Span, attachment: Attachment) -> bool:
    """Whether the Attachment record at ``span`` matches its CRC (0: not computed). The CRC
    field follows the data and covers every field before it; a record may carry extra bytes
    after it (MCAP's forward-compatible padding), so its place comes from the field lengths."""
    fields = 8 + 8 + 4 + len(attachment.name.encode()) + 4 + len(attachment.media_type.encode())
    crc_at = span.body + fields + 8 + len(attachment.data)
    if crc_at + 4 > span.end:
        return False
    (crc,) = struct.unpack_from("<I", buf, crc_at)
    return not crc or zlib.crc32(buf[span.body : crc_at]) == crc
