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
    HEAD,
    MAGIC,
    MESSAGE_FIELDS,
    Buffer,
    BufferStream,
    chunk_data,
    chunk_records,
    guard,
    parse_as,
    span_at,
)
from phri_data.errors import DatasetError

_INDEX_HEAD = struct.Struct("<HI")
_HEAD_BYTES = np.array([0, *range(1, 9), 9, 10, *range(15, 23)])
"""Bytes of a Message record checked against its index: opcode, length, channel id, log time."""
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
            chunk = _check_chunk(buf, where, ci.chunk_start_offset, ci)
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


@dataclass
class _ChunkFindings:
    """What `_check_chunk` found in one chunk: messages per channel, the log time span (ns) of
    the messages (None: no message) and problems that leave the chunk readable."""

    counts: dict[int, int]
    span: tuple[int, int] | None
    problems: list[str]


def _check_chunk(buf: Buffer, where: str, offset: int, ci: ChunkIndex) -> _ChunkFindings:
    """Check the chunk at ``offset`` against its ChunkIndex ``ci``; DatasetError naming the
    first problem that leaves its records unreadable.

    Every MessageIndex entry must point at a Message record of its channel and log time, every
    Message record in the chunk must be listed exactly once, the MessageIndex records must lie in
    the chunk's message index section, and message_start_time / message_end_time (ChunkIndex and
    Chunk record) must be the earliest / latest log time of the messages inside.
    """
    length = ci.chunk_length
    label = f"chunk at byte {offset}"
    span = span_at(buf, offset)
    if span is None or span.opcode != Opcode.CHUNK or span.end - span.offset != length:
        raise DatasetError(f"{where}: {label}: no chunk record of {length} bytes there")
    chunk = parse_as(buf, span, where, Chunk)
    data = chunk_data(chunk, f"{where}: {label}")
    problems = []
    section = (span.end, span.end + ci.message_index_length)
    parts, channels = [np.empty((0, 2), "<u8")], [np.empty(0, np.uint16)]
    for ch, index_offset in ci.message_index_offsets.items():
        entries, index_end = _message_index(buf, where, index_offset, ch)
        if not section[0] <= index_offset < index_end <= section[1]:
            problems.append(
                f"{label}: message index of channel {ch} at byte {index_offset} lies outside "
                f"the chunk's message index section (bytes {section[0]}..{section[1]})"
            )
        parts.append(entries)
        channels.append(np.full(len(entries), ch, np.uint16))
    entries, chans = np.concatenate(parts), np.concatenate(channels)
    if _index_is_exact(data, entries, chans):
        counts = dict(zip(*np.unique(chans, return_counts=True), strict=True))
        found = _ChunkFindings({int(c): int(k) for c, k in counts.items()}, None, problems)
        if entries.size:
            found.span = (int(entries[:, 0].min()), int(entries[:, 0].max()))
    else:  # compare with every Message record of the chunk
        found = _index_against_records(data, where, label, entries, chans)
        found.problems[:0] = problems
    problem = _time_problem(
        found.span,
        (ci.message_start_time, ci.message_end_time),
        (chunk.message_start_time, chunk.message_end_time),
    )
    if problem:
        found.problems.append(f"{label}: {problem}")
    return found


def _index_is_exact(data: bytes, entries: np.ndarray, chans: np.ndarray) -> bool:
    """True when the (K, 2) [log time, offset] ``entries`` of channels ``chans`` (K,) list
    every Message record of chunk ``data`` exactly once, each with its channel and log time.

    Vectorised: the indexed records are checked at their offsets, and only the gaps between
    them (e.g. Schema and Channel records) are walked record by record."""
    offs = entries[:, 1]
    if offs.size and int(offs.max()) + HEAD.size + MESSAGE_FIELDS.size > len(data):
        return False
    # opcode, record length, channel id and log time of every indexed record
    head = np.frombuffer(data, np.uint8)[offs.astype(np.int64)[:, None] + _HEAD_BYTES]
    # channel ids and log times compared byte-wise (little-endian, as stored): no copies
    said = np.ascontiguousarray(entries, "<u8").view(np.uint8).reshape(-1, 16)[:, :8]
    if (
        not (head[:, 0] == Opcode.MESSAGE).all()
        or not (head[:, 9:11] == chans.astype("<u2").view(np.uint8).reshape(-1, 2)).all()
        or not (head[:, 11:19] == said).all()
    ):
        return False
    lengths = head[:, 1:9].copy().view("<u8")[:, 0]
    if not (lengths <= len(data)).all():
        return False
    order = np.argsort(offs, kind="stable")
    starts = offs[order].astype(np.int64)
    ends = starts + HEAD.size + lengths[order].astype(np.int64)
    if ends.size and (int(ends[-1]) > len(data) or bool((ends[:-1] > starts[1:]).any())):
        return False  # an entry listed twice, or one pointing inside another record
    gap_lo, gap_hi = np.r_[0, ends], np.r_[starts, len(data)]
    gaps = gap_hi > gap_lo
    for lo, hi in zip(gap_lo[gaps].tolist(), gap_hi[gaps].tolist(), strict=True):
        pos = lo
        while pos < hi:
            if pos + HEAD.size > hi:
                return False
            op, n = HEAD.unpack_from(data, pos)
            if op == Opcode.MESSAGE or pos + HEAD.size + n > hi:
                return False  # a message no index lists, or records that do not line up
            pos += HEAD.size + n
    return True


def _index_against_records(
    data: bytes, where: str, label: str, entries: np.ndarray, chans: np.ndarray
) -> _ChunkFindings:
    """Walk every record of chunk ``data`` and compare its Message records with the index
    ``entries`` (K, 2) [log time, offset] of channels ``chans`` (K,): one problem per channel."""
    truth: dict[tuple[int, int], int] = {}  # (offset, channel) -> log time
    for rec in chunk_records(data, f"{where}: {label}"):
        if rec.opcode == Opcode.MESSAGE:
            if rec.length < MESSAGE_FIELDS.size:
                raise DatasetError(
                    f"{where}: {label}: message record at chunk byte "
                    f"{rec.body - HEAD.size} is too short"
                )
            ch, _, t, _ = MESSAGE_FIELDS.unpack_from(data, rec.body)
            truth[(rec.body - HEAD.size, ch)] = t
    found = _ChunkFindings({}, None, [])
    for (_, ch), _t in truth.items():
        found.counts[ch] = found.counts.get(ch, 0) + 1
    if truth:
        found.span = (min(truth.values()), max(truth.values()))
    listed: dict[tuple[int, int], int] = {}
    wrong: dict[int, list[tuple[int, int]]] = {}
    twice: dict[int, list[tuple[int, int]]] = {}
    for (t, off), ch in zip(entries.tolist(), chans.tolist(), strict=True):
        key = (off, ch)
        if truth.get(key) != t:
            wrong.setdefault(ch, []).append((off, t))
        elif key in listed:
            twice.setdefault(ch, []).append((off, t))
        listed[key] = t
    missed: dict[int, list[tuple[int, int]]] = {}
    for (off, ch), t in truth.items():
        if (off, ch) not in listed:
            missed.setdefault(ch, []).append((off, t))
    for ch in sorted(set(wrong) | set(twice) | set(missed)):
        said = []
        for what, found_here in (
            ("lists {} pointing at no message of that channel and log time", wrong),
            ("lists {} twice", twice),
            ("misses {}", missed),
        ):
            if ch in found_here:
                off, t = found_here[ch][0]
                n = len(found_here[ch])
                noun = (
                    ("1 entry" if n == 1 else f"{n} entries")
                    if found_here is wrong
                    else ("1 message" if n == 1 else f"{n} messages")
                )
                said.append(f"{what.format(noun)} (the first: log time {t} at chunk byte {off})")
        found.problems.append(f"{label}: message index of channel {ch} {' and '.join(said)}")
    return found


def _time_problem(
    span: tuple[int, int] | None, index: tuple[int, int], record: tuple[int, int]
) -> str | None:
    """What is wrong with a chunk's (message_start_time, message_end_time) in its ChunkIndex
    and Chunk record, given the (first, last) log time of its messages (None: no message, when
    the MCAP spec wants both times 0); ns."""
    actual = span or (0, 0)
    said = {"ChunkIndex": index, "Chunk record": record}
    wrong = {who: times for who, times in said.items() if times != actual}
    if not wrong:
        return None
    parts = []
    for times in dict.fromkeys(wrong.values()):
        who = " and ".join(w for w, t in wrong.items() if t == times)
        fields = [
            f"{name} {v}"
            for name, v, a in zip(
                ("message_start_time", "message_end_time"), times, actual, strict=True
            )
            if v != a
        ]
        verb = "say" if " and " in who else "says"
        parts.append(f"{who} {verb} {' and '.join(fields)}")
    what = f"log times {actual[0]}..{actual[1]} ns" if span else "no message"
    return f"{'; '.join(parts)}, but the chunk holds {what}"


def _message_index(buf: Buffer, where: str, offset: int, channel: int) -> tuple[np.ndarray, int]:
    """(K, 2) uint64 [log time, offset in chunk] entries of the MessageIndex at ``offset``, and
    the offset just after that record."""
    span = span_at(buf, offset)
    if span is None or span.opcode != Opcode.MESSAGE_INDEX or span.length < _INDEX_HEAD.size:
        raise DatasetError(f"{where}: no message index record at byte {offset}")
    ch, size = _INDEX_HEAD.unpack_from(buf, span.body)
    if ch != channel or size % 16 or _INDEX_HEAD.size + size != span.length:
        raise DatasetError(f"{where}: message index at byte {offset} is malformed")
    start = span.body + _INDEX_HEAD.size
    entries = np.frombuffer(buf, dtype="<u8", count=size // 8, offset=start).reshape(-1, 2)
    return entries, span.end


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
