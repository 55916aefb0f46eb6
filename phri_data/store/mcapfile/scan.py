"""Sequential, damage-tolerant scan of an MCAP file into per-channel message payloads.

`scan_mcap` reads the records in file order with the one record walk (`walk.Walk`: magic, then
opcode u8 + length u64 + body, see the MCAP specification) and never needs the summary
section, so it also reads files whose recorder was killed (no footer, a half-written last
chunk). What it keeps:

* schemas and channels (also those repeated inside chunks);
* every message of the requested topics (all topics by default), in file order, as
  ``(log_time_ns, payload)``;
* Metadata records (name -> {key: value}) and attachment names.

A chunk that fails to decompress, whose uncompressed CRC does not match or whose records do
not parse is skipped and counted in `McapScan.damaged_chunks`; a record whose length cannot be
trusted is skipped by resynchronising on the next zstd chunk; each is one line in
`McapScan.problems`. The scan stops at the footer, or at the first record that runs past the
end (a truncated tail) and records where. Compression: "", "zstd" (the project's writer) and
"lz4" (through the ``lz4`` package that ``mcap`` already depends on).

Inside a chunk the records are parsed with plain ``struct.unpack_from`` over the decompressed
bytes: about 1 µs per message, against ~10 µs for `mcap.reader`'s per-message dataclasses,
which matters for the 1 kHz topics of a session (`phri view`).
"""

from __future__ import annotations

import os
import struct
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

from phri_data.errors import DatasetError
from phri_data.store.mcapfile.records import HEAD, MAGIC, MESSAGE_FIELDS, Buffer, chunk_records
from phri_data.store.mcapfile.walk import Record, Walk

_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_ATTACHMENT, _OP_METADATA = 0x09, 0x0C
_MESSAGE_HEAD: Final = MESSAGE_FIELDS
_SCAN_ERRORS: Final = (struct.error, UnicodeDecodeError, IndexError)


@dataclass(frozen=True)
class SchemaInfo:
    """An MCAP Schema record: ``name`` (e.g. "sensor_msgs/msg/JointState"), encoding, text."""

    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelInfo:
    """An MCAP Channel record."""

    topic: str
    schema_id: int
    message_encoding: str


@dataclass(frozen=True)
class AttachmentInfo:
    """An MCAP Attachment record."""

    name: str
    media_type: str
    log_time_ns: int
    create_time_ns: int
    data: bytes


@dataclass
class McapScan:
    """What `scan_mcap` found. ``messages[topic]`` lists ``(log_time_ns, payload)`` in file
    order; ``complete`` is True when the file ended with its footer and magic; ``problems``:
    the damage met on the way (one line each, in file order; ``stop_reason`` says why a scan
    ended before the footer)."""

    path: Path
    file_bytes: int
    schemas: dict[int, SchemaInfo] = field(default_factory=dict)
    channels: dict[int, ChannelInfo] = field(default_factory=dict)
    messages: dict[str, list[tuple[int, bytes]]] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    attachments: list[AttachmentInfo] = field(default_factory=list)
    profile: str = ""
    chunks: int = 0
    damaged_chunks: int = 0
    bytes_read: int = 0
    complete: bool = False
    stop_reason: str = ""
    problems: list[str] = field(default_factory=list)

    def schema_of(self, topic: str) -> SchemaInfo | None:
        """The schema of the first channel named ``topic``, or None."""
        for channel in self.channels.values():
            if channel.topic == topic:
                return self.schemas.get(channel.schema_id)
        return None

    def message_count(self) -> int:
        return sum(len(v) for v in self.messages.values())


def scan_mcap(path: str | os.PathLike[str], topics: Iterable[str] | None = None) -> McapScan:
    """Scan ``path`` (see module docstring); keep the messages of ``topics`` (None = all).

    Raises DatasetError when the file cannot be read or does not start with the MCAP magic;
    damage after the magic is reported in the result, not raised.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as err:
        raise DatasetError(f"{p}: cannot read MCAP file: {err.strerror or err}") from err
    if not data.startswith(MAGIC):
        what = "an empty file" if not data else f"starts with {data[:8]!r}"
        raise DatasetError(f"{p}: not an MCAP file ({what}, expected the MCAP magic)")
    scan = McapScan(path=p, file_bytes=len(data))
    wanted = None if topics is None else frozenset(topics)
    _Scanner(scan, wanted).run(data)
    return scan


def has_footer(path: str | os.PathLike[str]) -> bool:
    """True when ``path`` ends with a Footer record and the closing magic (a file that was
    closed properly); reads only the last 37 bytes."""
    tail = len(MAGIC) + 9 + 20
    try:
        with open(path, "rb") as f:
            f.seek(0, os.SEEK_END)
            if f.tell() < tail + len(MAGIC):
                return False
            f.seek(-tail, os.SEEK_END)
            data = f.read(tail)
    except OSError:
        return False
    op, length = HEAD.unpack_from(data, 0)
    return op == _OP_FOOTER and length == 20 and data.endswith(MAGIC)


class _Scanner:
    def __init__(self, scan: McapScan, wanted: frozenset[str] | None) -> None:
        self.scan = scan
        self.wanted = wanted
        self.keep: dict[int, list[tuple[int, bytes]] | None] = {}

    def run(self, data: Buffer) -> None:
        scan, n = self.scan, len(data)
        walk = Walk(data, str(scan.path))
        try:
            for rec in walk:
                if rec.opcode == _OP_CHUNK:
                    self._chunk(walk, rec)
                    continue
                if rec.opcode == _OP_FOOTER:
                    scan.complete = bytes(data[rec.end :]) == MAGIC
                    scan.bytes_read = n
                    if not scan.complete:
                        scan.stop_reason = "footer not followed by the closing magic"
                    return
                try:
                    self._record(rec.opcode, data, rec.body, rec.end)
                except _SCAN_ERRORS as err:
                    problem = f"malformed record (opcode {rec.opcode:#x}) at byte {rec.offset}"
                    walk.record_failed(rec, f"{problem}: {err}")
                    continue
                scan.bytes_read = rec.end
            if walk.cut is not None:
                where = "at byte" if walk.cut + 9 > n else "inside a record at byte"
                scan.stop_reason = f"truncated {where} {walk.cut} of {n}"
            elif walk.halted:
                scan.stop_reason = walk.damage[-1].problem
            else:
                scan.stop_reason = f"truncated at byte {n} of {n} (no footer)"
        finally:
            scan.problems = [d.problem for d in walk.damage]
            scan.damaged_chunks = walk.chunks_lost

    def _record(self, op: int, body: Buffer, at: int, end: int) -> None:
        """Keep the record of opcode ``op`` whose body is ``body[at:end]``."""
        if op == _OP_MESSAGE:
            if end - at < _MESSAGE_HEAD.size:
                raise IndexError("message record too short")
            cid, _seq, log_time, _pub = _MESSAGE_HEAD.unpack_from(body, at)
            sink = self.keep.get(cid, ...)
            if sink is ...:
                sink = self._sink(cid)
            if sink is not None:
                sink.append((log_time, bytes(body[at + _MESSAGE_HEAD.size : end])))
        elif op == _OP_SCHEMA:
            sid = struct.unpack_from("<H", body, at)[0]
            name, pos = _string(body, at + 2, end)
            encoding, pos = _string(body, pos, end)
            n = struct.unpack_from("<I", body, pos)[0]
            data = bytes(body[pos + 4 : min(pos + 4 + n, end)])
            self.scan.schemas[sid] = SchemaInfo(name, encoding, data)
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, at)
            topic, pos = _string(body, at + 4, end)
            encoding, _ = _string(body, pos, end)
            self.scan.channels[cid] = ChannelInfo(topic, sid, encoding)
            self.keep.pop(cid, None)
        elif op == _OP_METADATA:
            name, pos = _string(body, at, end)
            self.scan.metadata[name] = _string_map(body, pos, end)
        elif op == _OP_ATTACHMENT:
            log_time, create_time = struct.unpack_from("<QQ", body, at)
            name, pos = _string(body, at + 16, end)
            media_type, pos = _string(body, pos, end)
            n = struct.unpack_from("<Q", body, pos)[0]
            blob = bytes(body[pos + 8 : min(pos + 8 + n, end)])
            self.scan.attachments.append(
                AttachmentInfo(name, media_type, log_time, create_time, blob)
            )
        elif op == _OP_HEADER:
            self.scan.profile, _ = _string(body, at, end)

    def _sink(self, cid: int) -> list[tuple[int, bytes]] | None:
        channel = self.scan.channels.get(cid)
        if channel is None:
            raise IndexError(f"message on undeclared channel {cid}")
        sink = None
        if self.wanted is None or channel.topic in self.wanted:
            sink = self.scan.messages.setdefault(channel.topic, [])
        self.keep[cid] = sink
        return sink

    def _chunk(self, walk: Walk, rec: Record) -> None:
        before = {k: len(v) for k, v in self.scan.messages.items()}
        self.scan.bytes_read = rec.end
        if walk.open_chunk(rec, self._chunk_records) is None:
            for topic, kept in self.scan.messages.items():  # nothing of a damaged chunk
                del kept[before.get(topic, 0) :]
            return
        self.scan.chunks += 1

    def _chunk_records(self, data: bytes, where: str) -> bool:
        """Keep the records of one decompressed chunk (the happy path of a scan: messages)."""
        keep, unpack, head = self.keep, _MESSAGE_HEAD.unpack_from, _MESSAGE_HEAD.size
        for op, at, end in chunk_records(data, where):
            if op != _OP_MESSAGE or end - at < head:
                self._record(op, data, at, end)
                continue
            cid, _seq, log_time, _pub = unpack(data, at)
            sink = keep.get(cid, ...)
            if sink is ...:
                sink = self._sink(cid)
            if sink is not None:
                sink.append((log_time, data[at + head : end]))
        return True


def _string(body: Buffer, at: int, limit: int) -> tuple[str, int]:
    """The string at ``body[at:]`` and the offset after it; IndexError past ``limit``."""
    n = struct.unpack_from("<I", body, at)[0]
    end = at + 4 + n
    if end > limit:
        raise IndexError("string runs past the record")
    return bytes(body[at + 4 : end]).decode("utf-8"), end


def _string_map(body: Buffer, at: int, limit: int) -> dict[str, str]:
    total = struct.unpack_from("<I", body, at)[0]
    pos, end = at + 4, at + 4 + total
    if end > limit:
        raise IndexError("map runs past the record")
    out: dict[str, str] = {}
    while pos < end:
        key, pos = _string(body, pos, end)
        out[key], pos = _string(body, pos, end)
    return out
