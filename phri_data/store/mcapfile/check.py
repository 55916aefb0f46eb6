"""Structural check of one MCAP file (what `phri dataset verify` asks of every session file).

`check_mcap` reads the summary with the ``mcap`` library's `SeekingReader`, walks the data
section's top-level records with the one record walk (`walk.Walk`: no chunk decompressed twice,
no message payload decoded) and checks:

* the opening and closing magic, the Header, the Footer, the summary CRC and every Summary
  Offset (it points at a group of records of its opcode);
* the data section: every record's length, ending with DataEnd; messages outside chunks;
* every chunk, listed in the summary or only found in the data section: its record is where
  the ChunkIndex says, it decompresses to the recorded size and its CRC-32 matches (a flipped
  bit anywhere in the data is found); every MessageIndex of the chunk: each entry points at a
  Message record of that channel with that log time, every Message record of the chunk is
  listed exactly once and the indexes lie in the chunk's message index section;
* every chunk's message_start_time / message_end_time (ChunkIndex and Chunk record) are the
  first / last log time of the messages inside (what Foxglove's indexed reader insists on);
* the Statistics record against the data section: chunk and message counts, per-channel counts
  and the time range of all messages;
* the Metadata records (returned, for session checks) and the attachments' CRCs.

Findings come in two kinds, both one-line strings (no exception for a bad file):

* ``problems``: damage, what makes the file not a valid MCAP (a CRC mismatch, a cut-off file,
  an index that points at the wrong bytes, a summary that indexes some chunks but not others);
* ``policy``: what a valid MCAP may lack but the project's own writer always writes (a summary,
  a Statistics record, chunk / message / metadata / attachment indexes, Schema and Channel
  records repeated in the summary, a summary offset section, messages only inside chunks), and
  the caller's requirements (``expected_topics``, ``profile``). The MCAP conformance suite's
  valid files give policy findings and no damage; a phri-data session file gives neither.

The function raises only `DatasetError`, and only for a buffer it cannot even index.
Independent of the dataset layout: usable on any MCAP.
"""

from __future__ import annotations

import io
import struct
import zlib
from collections.abc import Mapping
from dataclasses import dataclass, field

from mcap.opcode import Opcode
from mcap.reader import SeekingReader
from mcap.records import Attachment, Channel, Footer, Header, Metadata, Schema, SummaryOffset
from mcap.summary import Summary

from phri_data.errors import DatasetError
from phri_data.store.mcapfile.chunk_check import ChunkPlace, check_chunk
from phri_data.store.mcapfile.records import (
    FOOTER_BYTES,
    MAGIC,
    MESSAGE_FIELDS,
    Buffer,
    BufferStream,
    Span,
    guard,
    parse_as,
    span_at,
)
from phri_data.store.mcapfile.walk import Record, Walk

_REPAIR_HINT = "`phri dataset repair` rebuilds it from its readable chunks"
_U16 = struct.Struct("<H")


@dataclass
class McapCheck:
    """What `check_mcap` found: ``problems`` (damage) and ``policy`` (what a valid MCAP may
    lack, and the caller's requirements); see the module docstring. ``message_counts``: the
    Message records per topic in the data section (the message indexes' counts when those are
    exact)."""

    problems: list[str] = field(default_factory=list)
    policy: list[str] = field(default_factory=list)
    profile: str = ""
    topics: dict[str, str] = field(default_factory=dict)
    message_counts: dict[str, int] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: tuple[str, ...] = ()
    chunks: int = 0
    has_summary: bool = False

    @property
    def valid(self) -> bool:
        """No damage: a valid MCAP, whatever policy findings it has."""
        return not self.problems

    @property
    def ok(self) -> bool:
        """Neither damage nor a policy finding (what a phri-data session file must be)."""
        return not self.problems and not self.policy

    @property
    def findings(self) -> list[str]:
        """Every finding, damage first."""
        return [*self.problems, *self.policy]


@dataclass
class _DataSection:
    """What the walk of the data section found (offsets are file offsets)."""

    chunks: list[Record] = field(default_factory=list)
    indexes: dict[int, dict[int, int]] = field(default_factory=dict)
    """Chunk offset -> channel -> offset of the MessageIndex records that follow the chunk."""
    index_ends: dict[int, int] = field(default_factory=dict)
    """Chunk offset -> end of the MessageIndex records that follow it."""
    counts: dict[int, int] = field(default_factory=dict)
    """Messages outside chunks per channel."""
    span: tuple[int, int] | None = None
    """Log time range (ns) of the messages outside chunks."""
    channels: dict[int, tuple[str, int]] = field(default_factory=dict)
    """Channel id -> (topic, schema id) of the data section's Channel records (outside chunks,
    then those inside, added by the chunks' checks)."""
    schemas: dict[int, str] = field(default_factory=dict)
    """Schema id -> name, likewise."""
    metadata: list[Record] = field(default_factory=list)
    attachments: list[Record] = field(default_factory=list)
    clean: bool = True
    """The walk met no damage and ended with DataEnd."""


def check_mcap(
    buf: Buffer,
    where: str,
    expected_topics: Mapping[str, str] | None = None,
    profile: str | None = None,
) -> McapCheck:
    """Check the MCAP held in ``buf`` (``where`` names it in messages); see the module docstring.

    ``expected_topics`` maps topic -> schema name; missing, extra or differently typed channels
    are policy findings. ``profile``: the Header profile required (e.g. "ros2"), None for any.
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
    footer_at = n - len(MAGIC) - FOOTER_BYTES
    footer = _footer(buf, where, out)
    if footer is None:
        return out
    summary = _summary(buf, where, footer, out)
    out.has_summary = summary is not None
    if footer.summary_start and summary is None:
        return out  # a damaged summary: its offsets, and so the data section's end, are unknown
    indexed = {ci.chunk_start_offset for ci in summary.chunk_indexes} if summary else set()
    data = _walk_data(buf, where, footer.summary_start or footer_at, indexed, out)
    if summary is not None:
        _check_summary_offsets(buf, where, footer, footer_at, out)
    spans, chunk_counts, bad_chunks = _check_chunks(buf, where, summary, data, out)
    channels = _channels(summary, data)
    counts = dict.fromkeys(channels, 0)
    for found in (chunk_counts, data.counts):
        for ch, k in found.items():
            counts[ch] = counts.get(ch, 0) + k
    out.topics = {topic: schema for topic, schema in channels.values()}
    if expected_topics is not None:
        _check_topics(out.topics, expected_topics, out)
    out.message_counts = {
        (channels[ch][0] if ch in channels else f"channel {ch}"): k for ch, k in counts.items()
    }
    if summary is not None:
        _check_summary_contents(summary, data, counts, out)
        if data.clean and not bad_chunks:
            spans += [data.span] if data.span else []
            _check_statistics(summary, len(data.chunks), counts, spans, channels, out)
    _check_metadata_and_attachments(buf, where, summary, data, out)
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
        out.policy.append(f"Header profile is {header.profile!r}, expected {profile!r}")


def _footer(buf: Buffer, where: str, out: McapCheck) -> Footer | None:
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
    if footer.summary_start and not len(MAGIC) < footer.summary_start <= span.offset:
        out.problems.append(f"Footer points at summary byte {footer.summary_start}, outside")
        return None
    return footer


def _summary(buf: Buffer, where: str, footer: Footer, out: McapCheck) -> Summary | None:
    if footer.summary_start == 0:
        out.policy.append("no summary section (unindexed file)")
        return None
    crc_end = len(buf) - len(MAGIC) - 4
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
        out.policy.append("no summary section (unindexed file)")
    return summary


def _walk_data(
    buf: Buffer, where: str, end: int, indexed: set[int], out: McapCheck
) -> _DataSection:
    """Walk the data section (from the Header to ``end``): where its chunks, message indexes,
    Metadata and Attachments are, and the messages and channels outside chunks. Damage the walk
    meets at the chunks at ``indexed`` offsets is left to their own check (it names it)."""
    data = _DataSection()
    walk = Walk(buf, where, end=end)
    chunk: Record | None = None  # the chunk whose MessageIndex records may follow
    data_end = False
    for rec in walk:
        op = rec.opcode
        if op == Opcode.MESSAGE_INDEX and chunk is not None and rec.end - rec.body >= 2:
            data.indexes[chunk.offset][_U16.unpack_from(buf, rec.body)[0]] = rec.offset
            data.index_ends[chunk.offset] = rec.end
            continue
        chunk = None
        if op == Opcode.CHUNK:
            data.chunks.append(rec)
            data.indexes[rec.offset], data.index_ends[rec.offset] = {}, rec.end
            chunk = rec
        elif op == Opcode.MESSAGE:
            if rec.end - rec.body < MESSAGE_FIELDS.size:
                walk.record_failed(rec, f"message record at byte {rec.offset} is too short")
                continue
            ch, _, t, _ = MESSAGE_FIELDS.unpack_from(buf, rec.body)
            data.counts[ch] = data.counts.get(ch, 0) + 1
            lo, hi = data.span or (t, t)
            data.span = (min(lo, t), max(hi, t))
        elif op in (Opcode.SCHEMA, Opcode.CHANNEL):
            span = Span(op, rec.offset, rec.end - rec.body)
            try:
                if op == Opcode.SCHEMA:
                    schema = parse_as(buf, span, where, Schema)
                    data.schemas.setdefault(schema.id, schema.name)
                else:
                    channel = parse_as(buf, span, where, Channel)
                    data.channels.setdefault(channel.id, (channel.topic, channel.schema_id))
            except DatasetError as err:
                walk.record_failed(rec, str(err).removeprefix(f"{where}: "))
        elif op == Opcode.METADATA:
            data.metadata.append(rec)
        elif op == Opcode.ATTACHMENT:
            data.attachments.append(rec)
        elif op == Opcode.DATA_END:
            data_end = True
            break
    out.problems += [d.problem for d in walk.damage if d.offset not in indexed]
    if walk.cut is not None:
        out.problems.append(
            f"record at byte {walk.cut} runs past the end of the data section (byte {end})"
        )
    elif not data_end and not walk.halted:
        out.problems.append("the data section does not end with a DataEnd record")
    data.clean = data_end and not walk.damage
    return data


def _channels(summary: Summary | None, data: _DataSection) -> dict[int, tuple[str, str]]:
    """Channel id -> (topic, schema name): the summary's, else the data section's."""
    if summary is not None and summary.channels:
        schemas = summary.schemas
        return {
            cid: (ch.topic, schemas[ch.schema_id].name if ch.schema_id in schemas else "")
            for cid, ch in summary.channels.items()
        }
    return {cid: (topic, data.schemas.get(sid, "")) for cid, (topic, sid) in data.channels.items()}


def _check_chunks(
    buf: Buffer, where: str, summary: Summary | None, data: _DataSection, out: McapCheck
) -> tuple[list[tuple[int, int]], dict[int, int], int]:
    """Check every chunk (the summary's, then those only the data section has); returns the
    log time span of each readable chunk with messages, the messages per channel and the number
    of unreadable chunks. The Schemas and Channels inside chunks go into ``data``."""
    indexes = list(summary.chunk_indexes) if summary is not None else []
    places = [ChunkPlace.of(ci) for ci in indexes]
    listed = {p.offset for p in places}
    unindexed = [rec for rec in data.chunks if rec.offset not in listed]
    if indexes:
        out.problems += [
            f"chunk at byte {rec.offset} is not in the summary's chunk indexes" for rec in unindexed
        ]
    elif summary is not None and unindexed:
        out.policy.append("summary has no chunk indexes")
    for rec in unindexed:
        section = (rec.end, data.index_ends[rec.offset])
        length = rec.end - rec.offset
        places.append(ChunkPlace(rec.offset, length, data.indexes[rec.offset], section, None))
    counts: dict[int, int] = {}
    spans: list[tuple[int, int]] = []
    bad = 0
    for place in places:
        try:
            found = check_chunk(buf, where, place)
        except DatasetError as err:
            bad += 1
            out.problems.append(str(err).removeprefix(f"{where}: "))
            continue
        for ch, k in found.counts.items():
            counts[ch] = counts.get(ch, 0) + k
        spans += [found.span] if found.span else []
        out.problems += found.problems
        out.policy += found.policy
        for sid, schema in found.schemas.items():
            data.schemas.setdefault(sid, schema.name)
        for cid, channel in found.channels.items():
            data.channels.setdefault(cid, (channel.topic, channel.schema_id))
    out.chunks = len(places)
    return spans, counts, bad


def _check_summary_contents(
    summary: Summary, data: _DataSection, counts: Mapping[int, int], out: McapCheck
) -> None:
    """Policy: what the summary may lack (a Statistics record, the Schema and Channel records);
    damage: Channel records it repeats for some channels with messages but not for others."""
    if summary.statistics is None:
        out.policy.append("summary has no Statistics record")
    with_messages = {ch for ch, k in counts.items() if k}
    if with_messages and not summary.channels:
        out.policy.append("summary has no Channel records")
    elif with_messages - set(summary.channels):
        missing = sorted(with_messages - set(summary.channels))
        out.problems.append(f"summary has no Channel record of channels {missing} (with messages)")
    schema_ids = {ch.schema_id for ch in summary.channels.values()}
    schema_ids |= {sid for _, sid in data.channels.values()}
    if schema_ids - {0} and not summary.schemas:
        out.policy.append("summary has no Schema records")
    if data.counts and summary.chunk_indexes:
        n = sum(data.counts.values())
        out.policy.append(f"{n} messages outside chunks (an indexed reader does not see them)")


def _check_statistics(
    summary: Summary,
    chunks: int,
    counts: Mapping[int, int],
    spans: list[tuple[int, int]],
    channels: Mapping[int, tuple[str, str]],
    out: McapCheck,
) -> None:
    """The Statistics record against what the data section holds (a clean walk, every chunk
    readable)."""
    stats = summary.statistics
    if stats is None:
        return
    if stats.chunk_count != chunks:
        out.problems.append(
            f"Statistics says {stats.chunk_count} chunks, the data section holds {chunks}"
        )
    if spans:
        first, last = min(lo for lo, _ in spans), max(hi for _, hi in spans)
        if (stats.message_start_time, stats.message_end_time) != (first, last):
            out.problems.append(
                f"Statistics says messages span log times {stats.message_start_time}.."
                f"{stats.message_end_time} ns, the data section holds {first}..{last} ns"
            )
    total = sum(counts.values())
    if stats.message_count != total:
        out.problems.append(
            f"Statistics says {stats.message_count} messages, the data section holds {total}"
        )
    for ch in sorted(set(counts) | set(stats.channel_message_counts)):
        said, found = stats.channel_message_counts.get(ch, 0), counts.get(ch, 0)
        if said != found and stats.channel_message_counts:
            topic = channels[ch][0] if ch in channels else f"channel {ch}"
            out.problems.append(
                f"{topic}: Statistics says {said} messages, the data section holds {found}"
            )


def _check_summary_offsets(
    buf: Buffer, where: str, footer: Footer, footer_at: int, out: McapCheck
) -> None:
    """Every Summary Offset record must point at a group of records of its opcode inside the
    summary section (policy when there are none)."""
    start = footer.summary_offset_start
    if start == 0:
        out.policy.append("no summary offset section")
        return
    if not footer.summary_start <= start <= footer_at:
        out.problems.append(f"Footer points at summary offset byte {start}, outside the summary")
        return
    walk = Walk(buf, where, start=start, end=footer_at)
    for rec in walk:
        span = Span(rec.opcode, rec.offset, rec.end - rec.body)
        try:
            offset = parse_as(buf, span, where, SummaryOffset)
        except DatasetError as err:
            out.problems.append(f"summary offset at byte {rec.offset}: {err}")
            return
        lo, hi = offset.group_start, offset.group_start + offset.group_length
        ops = _opcodes(buf, where, lo, hi) if footer.summary_start <= lo <= hi <= start else None
        if ops is None or not ops <= {offset.group_opcode}:  # an empty group is allowed
            out.problems.append(
                f"summary offset at byte {rec.offset} does not point at a group of records of "
                f"opcode {offset.group_opcode:#x} (bytes {lo}..{hi})"
            )
    if walk.damage or walk.cut is not None:
        out.problems.append(f"summary offset section (bytes {start}..{footer_at}) is malformed")


def _opcodes(buf: Buffer, where: str, start: int, end: int) -> set[int] | None:
    """The opcodes of the records that exactly fill ``buf[start:end]`` (None: they do not)."""
    walk = Walk(buf, where, start=start, end=end)
    ops = {rec.opcode for rec in walk}
    return None if walk.damage or walk.cut is not None else ops


def _check_topics(found: Mapping[str, str], expected: Mapping[str, str], out: McapCheck) -> None:
    for topic, schema in expected.items():
        if topic not in found:
            out.policy.append(f"channel {topic} ({schema}) is missing")
        elif found[topic] != schema:
            out.policy.append(f"channel {topic} has schema {found[topic]!r}, expected {schema!r}")
    extra = sorted(set(found) - set(expected))
    if extra:
        out.policy.append(f"unexpected channels {extra}")


def _check_metadata_and_attachments(
    buf: Buffer, where: str, summary: Summary | None, data: _DataSection, out: McapCheck
) -> None:
    """The records the summary indexes, then those only the data section has (policy when the
    summary indexes none of that kind, damage when it indexes others)."""
    metadata = [(mi.name, mi.offset) for mi in summary.metadata_indexes] if summary else []
    attachments = [(ai.name, ai.offset) for ai in summary.attachment_indexes] if summary else []
    for kind, listed, found in (
        ("metadata", metadata, data.metadata),
        ("attachment", attachments, data.attachments),
    ):
        known = {offset for _, offset in listed}
        extra = [rec for rec in found if rec.offset not in known]
        if extra and summary is not None and listed:
            out.problems += [
                f"{kind} at byte {r.offset} is not in the summary's {kind} indexes" for r in extra
            ]
        elif extra and summary is not None:
            out.policy.append(f"summary has no {kind} indexes")
        listed.extend(("", rec.offset) for rec in extra)  # checked like the indexed ones
    for name, offset in metadata:
        label = f"metadata {name!r}" if name else f"metadata at byte {offset}"
        span = span_at(buf, offset)
        if span is None or span.opcode != Opcode.METADATA:
            out.problems.append(f"{label}: no Metadata record at byte {offset}")
            continue
        try:
            record = parse_as(buf, span, where, Metadata)
        except DatasetError as err:
            out.problems.append(f"{label}: {err}")
            continue
        out.metadata[record.name] = dict(record.metadata)
    names = []
    for name, offset in attachments:
        label = f"attachment {name!r}" if name else f"attachment at byte {offset}"
        span = span_at(buf, offset)
        if span is None or span.opcode != Opcode.ATTACHMENT or span.length < 4:
            out.problems.append(f"{label}: no Attachment record at byte {offset}")
            continue
        try:
            attachment = parse_as(buf, span, where, Attachment)
        except DatasetError as err:
            out.problems.append(f"{label}: {err}")
            continue
        if not attachment_crc_ok(buf, span, attachment):
            out.problems.append(f"attachment {attachment.name!r}: CRC mismatch")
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
