"""Sequential, damage-tolerant scan of an MCAP file into per-channel message payloads.

`scan_mcap` reads the records in file order (magic, then opcode u8 + length u64 + body, see
the MCAP specification) and never needs the summary section, so it also reads files whose
recorder was killed (no footer, a half-written last chunk). What it keeps:

* schemas and channels (also those repeated inside chunks);
* every message of the requested topics (all topics by default), in file order, as
  ``(log_time_ns, payload)``;
* Metadata records (name -> {key: value}) and attachment names.

A chunk that fails to decompress or whose uncompressed CRC does not match is skipped and
counted in `McapScan.damaged_chunks`; the scan stops at the first incomplete record (a
truncated tail) and records where. Compression: "" and "zstd" (the project's writer), plus
"lz4" through the ``lz4`` package that ``mcap`` already depends on.

The record loop is plain ``struct.unpack_from`` over one in-memory copy of the file: about
1 µs per message, against ~10 µs for `mcap.reader`'s per-message dataclasses, which matters
for the 1 kHz topics of a session (`phri view`).
"""

from __future__ import annotations

import os
import struct
import zlib
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Final

import zstandard

from phri_data.errors import DatasetError

MAGIC: Final = b"\x89MCAP0\r\n"
_OP_HEADER, _OP_FOOTER, _OP_SCHEMA, _OP_CHANNEL, _OP_MESSAGE, _OP_CHUNK = 1, 2, 3, 4, 5, 6
_OP_ATTACHMENT, _OP_METADATA, _OP_DATA_END = 0x09, 0x0C, 0x0F
_RECORD_HEAD: Final = struct.Struct("<BQ")
_MESSAGE_HEAD: Final = struct.Struct("<HIQQ")
_CHUNK_HEAD: Final = struct.Struct("<QQQI")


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
    order; ``complete`` is True when the file ended with its footer and magic."""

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
    _Scanner(scan, wanted).run(memoryview(data))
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
    op, length = _RECORD_HEAD.unpack_from(data, 0)
    return op == _OP_FOOTER and length == 20 and data.endswith(MAGIC)


class _Scanner:
    def __init__(self, scan: McapScan, wanted: frozenset[str] | None) -> None:
        self.scan = scan
        self.wanted = wanted
        self.keep: dict[int, list[tuple[int, bytes]] | None] = {}
        self.zstd = zstandard.ZstdDecompressor()

    def run(self, data: memoryview) -> None:
        pos, end = len(MAGIC), len(data)
        scan = self.scan
        while True:
            if pos + 9 > end:
                scan.stop_reason = f"truncated at byte {pos} of {end} (no footer)"
                break
            op, length = _RECORD_HEAD.unpack_from(data, pos)
            body_at = pos + 9
            if body_at + length > end:
                scan.stop_reason = f"truncated inside a record at byte {pos} of {end}"
                break
            body = data[body_at : body_at + length]
            try:
                if op == _OP_CHUNK:
                    self._chunk(body)
                elif op == _OP_FOOTER:
                    scan.complete = bytes(data[body_at + length :]) == MAGIC
                    scan.bytes_read = end
                    if not scan.complete:
                        scan.stop_reason = "footer not followed by the closing magic"
                    return
                else:
                    self._record(op, body)
            except (struct.error, UnicodeDecodeError, IndexError) as err:
                scan.stop_reason = f"malformed record (opcode {op:#x}) at byte {pos}: {err}"
                break
            pos = body_at + length
            scan.bytes_read = pos
        scan.complete = False

    def _record(self, op: int, body: memoryview) -> None:
        if op == _OP_MESSAGE:
            self._message(body)
        elif op == _OP_SCHEMA:
            sid = struct.unpack_from("<H", body, 0)[0]
            name, at = _string(body, 2)
            encoding, at = _string(body, at)
            n = struct.unpack_from("<I", body, at)[0]
            self.scan.schemas[sid] = SchemaInfo(name, encoding, bytes(body[at + 4 : at + 4 + n]))
        elif op == _OP_CHANNEL:
            cid, sid = struct.unpack_from("<HH", body, 0)
            topic, at = _string(body, 4)
            encoding, _ = _string(body, at)
            self.scan.channels[cid] = ChannelInfo(topic, sid, encoding)
            self.keep.pop(cid, None)
        elif op == _OP_METADATA:
            name, at = _string(body, 0)
            self.scan.metadata[name] = _string_map(body, at)
        elif op == _OP_ATTACHMENT:
            log_time, create_time = struct.unpack_from("<QQ", body, 0)
            name, at = _string(body, 16)
            media_type, at = _string(body, at)
            n = struct.unpack_from("<Q", body, at)[0]
            blob = bytes(body[at + 8 : at + 8 + n])
            self.scan.attachments.append(
                AttachmentInfo(name, media_type, log_time, create_time, blob)
            )
        elif op == _OP_HEADER:
            self.scan.profile, _ = _string(body, 0)

    def _message(self, body: memoryview) -> None:
        cid, _seq, log_time, _pub = _MESSAGE_HEAD.unpack_from(body, 0)
        sink = self.keep.get(cid, ...)
        if sink is ...:
            sink = self._sink(cid)
        if sink is not None:
            sink.append((log_time, bytes(body[_MESSAGE_HEAD.size :])))

    def _sink(self, cid: int) -> list[tuple[int, bytes]] | None:
        channel = self.scan.channels.get(cid)
        if channel is None:
            raise IndexError(f"message on undeclared channel {cid}")
        sink = None
        if self.wanted is None or channel.topic in self.wanted:
            sink = self.scan.messages.setdefault(channel.topic, [])
        self.keep[cid] = sink
        return sink

    def _chunk(self, body: memoryview) -> None:
        _start, _end, size, crc = _CHUNK_HEAD.unpack_from(body, 0)
        compression, at = _string(body, _CHUNK_HEAD.size)
        n = struct.unpack_from("<Q", body, at)[0]
        payload = body[at + 8 : at + 8 + n]
        try:
            records = self._decompress(compression, payload, size)
        except Exception:  # any codec failure means a damaged chunk
            self.scan.damaged_chunks += 1
            return
        if len(records) != size or (crc and zlib.crc32(records) != crc):
            self.scan.damaged_chunks += 1
            return
        view, pos = memoryview(records), 0
        before = {k: len(v) for k, v in self.scan.messages.items()}
        try:
            while pos + 9 <= len(view):
                op, length = _RECORD_HEAD.unpack_from(view, pos)
                self._record(op, view[pos + 9 : pos + 9 + length])
                pos += 9 + length
        except (struct.error, UnicodeDecodeError, IndexError):
            for topic, kept in self.scan.messages.items():
                del kept[before.get(topic, 0) :]
            self.scan.damaged_chunks += 1
            return
        self.scan.chunks += 1

    def _decompress(self, compression: str, payload: memoryview, size: int) -> bytes:
        if compression == "":
            return bytes(payload)
        if compression == "zstd":
            return self.zstd.decompress(payload, max_output_size=size)
        if compression == "lz4":
            import lz4.frame  # type: ignore[import-untyped]

            return bytes(lz4.frame.decompress(bytes(payload)))
        raise ValueError(f"unsupported chunk compression {compression!r}")


def _string(body: memoryview, at: int) -> tuple[str, int]:
    n = struct.unpack_from("<I", body, at)[0]
    end = at + 4 + n
    if end > len(body):
        raise IndexError("string runs past the record")
    return bytes(body[at + 4 : end]).decode("utf-8"), end


def _string_map(body: memoryview, at: int) -> dict[str, str]:
    total = struct.unpack_from("<I", body, at)[0]
    pos, end = at + 4, at + 4 + total
    out: dict[str, str] = {}
    while pos < end:
        key, pos = _string(body, pos)
        out[key], pos = _string(body, pos)
    return out
