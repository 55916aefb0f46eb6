"""One chunk of an MCAP checked against its ChunkIndex and message indexes (`check_mcap`).

`check_chunk` decompresses the chunk, checks its record, its CRC, every MessageIndex entry
(a Message record of that channel and log time at that offset, every Message listed exactly
once, the indexes inside the chunk's index section) and its message_start_time /
message_end_time in the ChunkIndex and the Chunk record against the first / last log time of
the messages inside (Foxglove's indexed reader refuses a chunk whose times miss a message).
A fast numpy path compares the index with the records' fixed heads; only a chunk that fails it
is walked record by record to name the problem. The chunk is described by a `ChunkPlace`: its
ChunkIndex, or for a chunk the summary does not index, what the walk of the data section found.

A chunk without any message index is valid MCAP (they are optional); that is reported as
policy, apart from damage (`ChunkFindings.policy`).
"""

from __future__ import annotations

import struct
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, ChunkIndex, Schema

from phri_data.errors import DatasetError
from phri_data.store.mcapfile.records import (
    HEAD,
    MESSAGE_FIELDS,
    Buffer,
    Inner,
    chunk_data,
    chunk_records,
    inner_record,
    parse_as,
    span_at,
)

_INDEX_HEAD = struct.Struct("<HI")
_HEAD_BYTES = np.array([0, *range(1, 9), 9, 10, *range(15, 23)])
"""Bytes of a Message record checked against its index: opcode, length, channel id, log time."""


@dataclass(frozen=True)
class ChunkPlace:
    """Where a chunk and its message indexes are said to be (file offsets): ``length`` of the
    Chunk record, MessageIndex ``index_offsets`` per channel, the ``index_section`` (start, end)
    they must lie in, and the ChunkIndex's (message_start_time, message_end_time) ns
    (``index_times``; None for a chunk no ChunkIndex lists)."""

    offset: int
    length: int
    index_offsets: Mapping[int, int]
    index_section: tuple[int, int]
    index_times: tuple[int, int] | None

    @classmethod
    def of(cls, ci: ChunkIndex) -> ChunkPlace:
        """The place a ChunkIndex says its chunk is."""
        end = ci.chunk_start_offset + ci.chunk_length
        return cls(
            offset=ci.chunk_start_offset,
            length=ci.chunk_length,
            index_offsets=ci.message_index_offsets,
            index_section=(end, end + ci.message_index_length),
            index_times=(ci.message_start_time, ci.message_end_time),
        )


@dataclass
class ChunkFindings:
    """What `check_chunk` found in one chunk: messages per channel, the log time span (ns) of
    the messages (None: no message), problems that leave the chunk readable, policy findings
    (a valid chunk without message indexes) and the Schema and Channel records inside."""

    counts: dict[int, int]
    span: tuple[int, int] | None
    problems: list[str]
    policy: list[str] = field(default_factory=list)
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)


def check_chunk(buf: Buffer, where: str, place: ChunkPlace) -> ChunkFindings:
    """Check the chunk at ``place``; DatasetError naming the first problem that leaves its
    records unreadable.

    Every MessageIndex entry must point at a Message record of its channel and log time, every
    Message record in the chunk must be listed exactly once (a chunk with no MessageIndex at all
    is a policy finding), the MessageIndex records must lie in the chunk's message index section,
    and message_start_time / message_end_time (ChunkIndex and Chunk record) must be the earliest /
    latest log time of the messages inside.
    """
    offset, length = place.offset, place.length
    label = f"chunk at byte {offset}"
    span = span_at(buf, offset)
    if span is None or span.opcode != Opcode.CHUNK or span.end - span.offset != length:
        raise DatasetError(f"{where}: {label}: no chunk record of {length} bytes there")
    chunk = parse_as(buf, span, where, Chunk)
    data = chunk_data(chunk, f"{where}: {label}")
    problems = []
    section = place.index_section
    parts, channels = [np.empty((0, 2), "<u8")], [np.empty(0, np.uint16)]
    for ch, index_offset in place.index_offsets.items():
        entries, index_end = _message_index(buf, where, index_offset, ch)
        if not section[0] <= index_offset < index_end <= section[1]:
            problems.append(
                f"{label}: message index of channel {ch} at byte {index_offset} lies outside "
                f"the chunk's message index section (bytes {section[0]}..{section[1]})"
            )
        parts.append(entries)
        channels.append(np.full(len(entries), ch, np.uint16))
    entries, chans = np.concatenate(parts), np.concatenate(channels)
    others = _index_is_exact(data, entries, chans) if place.index_offsets else None
    if others is not None:
        counts = dict(zip(*np.unique(chans, return_counts=True), strict=True))
        found = ChunkFindings({int(c): int(k) for c, k in counts.items()}, None, problems)
        if entries.size:
            found.span = (int(entries[:, 0].min()), int(entries[:, 0].max()))
    else:  # compare with every Message record of the chunk
        truth, others = _chunk_messages(data, where, label)
        found = _findings(truth)
        if place.index_offsets:
            found.problems += _index_against(truth, entries, chans, label)
        elif truth:
            found.policy.append(f"{label} has no message indexes")
        found.problems[:0] = problems
    _schemas_and_channels(data, others, f"{where}: {label}", found)
    said = {"Chunk record": (chunk.message_start_time, chunk.message_end_time)}
    if place.index_times is not None:
        said = {"ChunkIndex": place.index_times, **said}
    problem = _time_problem(found.span, said)
    if problem:
        found.problems.append(f"{label}: {problem}")
    return found


def _schemas_and_channels(
    data: bytes, records: list[Inner], where: str, out: ChunkFindings
) -> None:
    """Parse the Schema and Channel records among ``records`` of chunk ``data`` into ``out``."""
    for rec in records:
        if rec[0] == Opcode.SCHEMA or rec[0] == Opcode.CHANNEL:
            parsed = inner_record(data, rec, where)
            if isinstance(parsed, Schema):
                out.schemas[parsed.id] = parsed
            elif isinstance(parsed, Channel):
                out.channels[parsed.id] = parsed


def _index_is_exact(data: bytes, entries: np.ndarray, chans: np.ndarray) -> list[Inner] | None:
    """The records of chunk ``data`` that are not messages, when the (K, 2) [log time, offset]
    ``entries`` of channels ``chans`` (K,) list every Message record of the chunk exactly once,
    each with its channel and log time; None otherwise.

    Vectorised: the indexed records are checked at their offsets, and only the gaps between
    them (e.g. Schema and Channel records) are walked record by record."""
    offs = entries[:, 1]
    if offs.size and int(offs.max()) + HEAD.size + MESSAGE_FIELDS.size > len(data):
        return None
    # opcode, record length, channel id and log time of every indexed record
    head = np.frombuffer(data, np.uint8)[offs.astype(np.int64)[:, None] + _HEAD_BYTES]
    # channel ids and log times compared byte-wise (little-endian, as stored): no copies
    said = np.ascontiguousarray(entries, "<u8").view(np.uint8).reshape(-1, 16)[:, :8]
    if (
        not (head[:, 0] == Opcode.MESSAGE).all()
        or not (head[:, 9:11] == chans.astype("<u2").view(np.uint8).reshape(-1, 2)).all()
        or not (head[:, 11:19] == said).all()
    ):
        return None
    lengths = head[:, 1:9].copy().view("<u8")[:, 0]
    if not (lengths <= len(data)).all():
        return None
    order = np.argsort(offs, kind="stable")
    starts = offs[order].astype(np.int64)
    ends = starts + HEAD.size + lengths[order].astype(np.int64)
    if ends.size and (int(ends[-1]) > len(data) or bool((ends[:-1] > starts[1:]).any())):
        return None  # an entry listed twice, or one pointing inside another record
    gap_lo, gap_hi = np.r_[0, ends], np.r_[starts, len(data)]
    gaps = gap_hi > gap_lo
    others: list[Inner] = []
    for lo, hi in zip(gap_lo[gaps].tolist(), gap_hi[gaps].tolist(), strict=True):
        pos = lo
        while pos < hi:
            if pos + HEAD.size > hi:
                return None
            op, n = HEAD.unpack_from(data, pos)
            if op == Opcode.MESSAGE or pos + HEAD.size + n > hi:
                return None  # a message no index lists, or records that do not line up
            others.append((op, pos + HEAD.size, pos + HEAD.size + n))
            pos += HEAD.size + n
    return others


def _chunk_messages(
    data: bytes, where: str, label: str
) -> tuple[dict[tuple[int, int], int], list[Inner]]:
    """Every Message record of chunk ``data`` as (record offset, channel) -> log time, and the
    other records."""
    truth: dict[tuple[int, int], int] = {}
    others: list[Inner] = []
    for rec in chunk_records(data, f"{where}: {label}"):
        op, body, end = rec
        if op != Opcode.MESSAGE:
            others.append(rec)
            continue
        if end - body < MESSAGE_FIELDS.size:
            raise DatasetError(
                f"{where}: {label}: message record at chunk byte {body - HEAD.size} is too short"
            )
        ch, _, t, _ = MESSAGE_FIELDS.unpack_from(data, body)
        truth[(body - HEAD.size, ch)] = t
    return truth, others


def _findings(truth: dict[tuple[int, int], int]) -> ChunkFindings:
    """Counts per channel and the log time span of the messages ``truth``."""
    found = ChunkFindings({}, None, [])
    for _, ch in truth:
        found.counts[ch] = found.counts.get(ch, 0) + 1
    if truth:
        found.span = (min(truth.values()), max(truth.values()))
    return found


def _index_against(
    truth: dict[tuple[int, int], int], entries: np.ndarray, chans: np.ndarray, label: str
) -> list[str]:
    """The index ``entries`` (K, 2) [log time, offset] of channels ``chans`` (K,) compared with
    the chunk's Message records ``truth``: one problem per channel."""
    problems: list[str] = []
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
        problems.append(f"{label}: message index of channel {ch} {' and '.join(said)}")
    return problems


def _time_problem(span: tuple[int, int] | None, said: Mapping[str, tuple[int, int]]) -> str | None:
    """What is wrong with a chunk's (message_start_time, message_end_time) as ``said`` by its
    ChunkIndex and / or Chunk record, given the (first, last) log time of its messages (None: no
    message, when the MCAP spec wants both times 0); ns."""
    actual = span or (0, 0)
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
    # a record may carry extra bytes after its fields (MCAP's forward-compatible padding)
    if ch != channel or size % 16 or _INDEX_HEAD.size + size > span.length:
        raise DatasetError(f"{where}: message index at byte {offset} is malformed")
    start = span.body + _INDEX_HEAD.size
    entries = np.frombuffer(buf, dtype="<u8", count=size // 8, offset=start).reshape(-1, 2)
    return entries, span.end
