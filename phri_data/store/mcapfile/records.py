"""Fault-tolerant access to MCAP records in an in-memory buffer (``bytes`` or an ``mmap``).

The record-level layer below `walk` (the one walk over a file's records) and the users of both,
`scan` (the viewer), `check` (verify), `recovery` (repair) and `decode` (regenerating tables).
Records are parsed with ``struct`` where speed matters and with the ``mcap`` library's own
record classes elsewhere; what this module adds is bounds checking and error containment for
untrusted bytes:

* `guard` turns every decoding failure (a truncated record, a bad length or UTF-8 string, corrupt
  zstd data, a CRC mismatch) into a `DatasetError` naming the file and byte offset, so callers
  only ever see `PhriDataError`;
* `decompress` / `chunk_data` decompress a Chunk's records ("", zstd, lz4) and check their CRC-32,
  refusing sizes above `MAX_CHUNK_BYTES` before allocating anything;
* `chunk_records` walks the records inside a decompressed chunk without building one Python
  object per message (offsets only), which keeps `phri dataset verify` near disk speed;
* `next_chunk_start` finds the next plausible zstd Chunk record after damage (resynchronises a
  sequential walk whose record lengths can no longer be trusted).

Offsets are bytes from the start of the file; a record at ``offset`` has its 1-byte opcode there,
its u64 body length at ``offset + 1`` and its body at ``offset + 9`` (MCAP spec v0). A record may
be longer than its fields (MCAP lets writers pad records for forward compatibility): parsers read
the fields they know and ignore the rest.
"""

from __future__ import annotations

import io
import mmap
import struct
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Final, TypeVar

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.exceptions import McapError
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Chunk,
    Footer,
    Header,
    McapRecord,
    Message,
    MessageIndex,
    Metadata,
    Schema,
    Statistics,
    SummaryOffset,
)

from phri_data.errors import DatasetError

Buffer = bytes | bytearray | memoryview | mmap.mmap
"""What the parsers read: a whole file's bytes (an mmap for large files)."""

MAGIC: Final = b"\x89MCAP0\r\n"
HEAD: Final = struct.Struct("<BQ")
"""Record head: opcode (u8), body length (u64)."""
MESSAGE_FIELDS: Final = struct.Struct("<HIQQ")
"""Message body head: channel id, sequence, log time, publish time (22 bytes)."""
FOOTER_BYTES: Final = 9 + 20
"""A Footer record: head + summary start, summary offset start, summary CRC."""
MAX_CHUNK_BYTES: Final = 1 << 30
"""Largest uncompressed chunk accepted (1 GiB): a corrupt size field cannot allocate more."""
_CHUNK_SIGNATURE: Final = b"\x04\x00\x00\x00zstd"
"""Bytes 37..45 after a zstd Chunk record's opcode (compression string length + name)."""
_SIGNATURE_OFFSET: Final = 1 + 8 + 8 + 8 + 8 + 4

_DECODE_ERRORS: Final = (
    McapError,
    struct.error,
    ValueError,  # also UnicodeDecodeError and mcap's CRCValidationError
    IndexError,
    KeyError,
    OverflowError,
    EOFError,
    zstandard.ZstdError,
)

_READERS: Final[dict[int, Callable[[ReadDataStream], McapRecord]]] = {
    Opcode.HEADER: Header.read,
    Opcode.SCHEMA: Schema.read,
    Opcode.CHANNEL: Channel.read,
    Opcode.METADATA: Metadata.read,
    Opcode.ATTACHMENT: Attachment.read,
    Opcode.CHUNK: Chunk.read,
    Opcode.MESSAGE_INDEX: MessageIndex.read,
    Opcode.FOOTER: Footer.read,
    Opcode.STATISTICS: Statistics.read,
    Opcode.SUMMARY_OFFSET: SummaryOffset.read,
}

Inner = tuple[int, int, int]
"""A record inside a decompressed chunk: (opcode, body offset, end offset) in the chunk."""
CHUNK_HEAD: Final = struct.Struct("<QQQI")
"""Chunk body head: message start time, message end time, uncompressed size, uncompressed CRC."""


@contextmanager
def guard(where: str) -> Iterator[None]:
    """Re-raise any decoding failure inside the block as a DatasetError prefixed by ``where``."""
    try:
        yield
    except DatasetError:
        raise
    except _DECODE_ERRORS as err:
        raise DatasetError(f"{where}: {type(err).__name__}: {err}") from err


@dataclass(frozen=True)
class Span:
    """One record in a buffer: opcode, offset of its opcode byte, body length."""

    opcode: int
    offset: int
    length: int

    @property
    def body(self) -> int:
        """Offset of the record body."""
        return self.offset + HEAD.size

    @property
    def end(self) -> int:
        """Offset just after the record."""
        return self.offset + HEAD.size + self.length


def span_at(buf: Buffer, offset: int) -> Span | None:
    """The record at ``offset``, or None if its head or body runs past the end of ``buf``."""
    if offset < 0 or offset + HEAD.size > len(buf):
        return None
    opcode, length = HEAD.unpack_from(buf, offset)
    span = Span(opcode, offset, length)
    return span if span.end <= len(buf) else None


class BufferStream(io.RawIOBase):
    """A read-only, seekable raw stream over a buffer without copying it (for mcap readers)."""

    def __init__(self, buf: Buffer) -> None:
        super().__init__()
        self._view = memoryview(buf).cast("B")
        self._pos = 0

    def readable(self) -> bool:
        return True

    def seekable(self) -> bool:
        return True

    def readinto(self, b: bytearray | memoryview) -> int:  # type: ignore[override]
        n = max(0, min(len(b), len(self._view) - self._pos))
        memoryview(b).cast("B")[:n] = self._view[self._pos : self._pos + n]
        self._pos += n
        return n

    def seek(self, offset: int, whence: int = io.SEEK_SET) -> int:
        base = {io.SEEK_SET: 0, io.SEEK_CUR: self._pos, io.SEEK_END: len(self._view)}[whence]
        if base + offset < 0:
            raise ValueError(f"seek to {base + offset} before the start")
        self._pos = base + offset
        return self._pos

    def tell(self) -> int:
        return self._pos


def parse_record(buf: Buffer, span: Span, where: str) -> McapRecord | None:
    """The record at ``span`` parsed by the mcap library (None for opcodes it is not asked to
    parse here); DatasetError if the body does not parse or its fields overrun the record."""
    reader = _READERS.get(span.opcode)
    if reader is None:
        return None
    with guard(f"{where}: record at byte {span.offset}"):
        stream = ReadDataStream(io.BytesIO(bytes(memoryview(buf)[span.body : span.end])))
        record = reader(stream)
        if stream.count > span.length:
            raise DatasetError(f"{where}: record at byte {span.offset} overruns its length")
    return record


R = TypeVar("R", bound=McapRecord)


def parse_as(buf: Buffer, span: Span, where: str, cls: type[R]) -> R:
    """`parse_record`, requiring a record of type ``cls``; DatasetError otherwise."""
    record = parse_record(buf, span, where)
    if not isinstance(record, cls):
        raise DatasetError(f"{where}: record at byte {span.offset} is not a {cls.__name__}")
    return record


def chunk_data(chunk: Chunk, where: str) -> bytes:
    """The uncompressed records of a parsed Chunk record, CRC-32 checked (`decompress`)."""
    return decompress(
        chunk.compression, chunk.data, chunk.uncompressed_size, chunk.uncompressed_crc, where
    )


def decompress(
    compression: str,
    payload: bytes | memoryview,
    size: int,
    crc: int,
    where: str,
    zstd: zstandard.ZstdDecompressor | None = None,
) -> bytes:
    """A Chunk's uncompressed records from its ``compression`` ("", "zstd" or "lz4"),
    compressed ``payload``, ``size`` (uncompressed_size) and ``crc`` (uncompressed_crc, 0: none);
    ``zstd``: a decompressor to reuse (one per thread).

    Raises DatasetError for an unsupported compression, a size above `MAX_CHUNK_BYTES`,
    corrupt compressed data, a size that differs from the record's, or a CRC mismatch.
    """
    if size > MAX_CHUNK_BYTES:
        raise DatasetError(f"{where}: chunk claims {size} bytes (corrupt?)")
    if compression == "zstd":
        with guard(f"{where}: zstd"):
            declared = zstandard.frame_content_size(payload)
            if declared > MAX_CHUNK_BYTES:
                raise DatasetError(f"{where}: zstd frame claims {declared} bytes (corrupt?)")
            data = (zstd or zstandard.ZstdDecompressor()).decompress(payload, max_output_size=size)
    elif compression == "":
        data = bytes(payload)
    elif compression == "lz4":
        import lz4.frame  # type: ignore[import-untyped]  # a dependency of mcap

        try:
            data = bytes(lz4.frame.decompress(bytes(payload)))
        except RuntimeError as err:  # lz4's error for corrupt frames
            raise DatasetError(f"{where}: lz4: {err}") from err
    else:
        raise DatasetError(f"{where}: unsupported chunk compression {compression!r}")
    if len(data) != size:
        raise DatasetError(f"{where}: chunk holds {len(data)} bytes, its record says {size}")
    if crc and zlib.crc32(data) != crc:
        raise DatasetError(f"{where}: chunk CRC mismatch (data corrupted)")
    return data


def partial_chunk_data(buf: Buffer, offset: int) -> bytes:
    """What a zstd decoder can still read from a Chunk record cut off by the end of the file
    (b"" if its head is incomplete or it is not zstd); unverified (no CRC)."""
    body = offset + HEAD.size
    head = struct.Struct("<QQQII")
    if body + head.size + 4 + 8 > len(buf):
        return b""
    _, _, size, _, name_len = head.unpack_from(buf, body)
    name_at = body + head.size
    if name_len != 4 or bytes(buf[name_at : name_at + 4]) != b"zstd" or size > MAX_CHUNK_BYTES:
        return b""
    data_at = name_at + 4 + 8
    try:
        return bytes(zstandard.ZstdDecompressor().decompressobj().decompress(buf[data_at:]))
    except zstandard.ZstdError:
        return b""


def chunk_records(data: bytes, where: str, strict: bool = True) -> Iterator[Inner]:
    """Every record inside decompressed chunk ``data``, in order, as (opcode, body, end).

    ``strict``: a record running past the end raises DatasetError; otherwise the walk stops there
    (for the readable prefix of a partial chunk).
    """
    pos, n, unpack = 0, len(data), HEAD.unpack_from
    while pos < n:
        if pos + 9 > n:
            if strict:
                raise DatasetError(f"{where}: chunk ends inside a record head at byte {pos}")
            return
        opcode, length = unpack(data, pos)
        end = pos + 9 + length
        if end > n:
            if strict:
                raise DatasetError(f"{where}: record at chunk byte {pos} runs past the chunk")
            return
        yield opcode, pos + 9, end
        pos = end


def message_at(data: Buffer, body: int, end: int, where: str) -> Message:
    """The Message record whose body spans ``data[body:end]``."""
    if end - body < MESSAGE_FIELDS.size:
        raise DatasetError(f"{where}: message record of {end - body} bytes is too short")
    channel, seq, log_time, pub_time = MESSAGE_FIELDS.unpack_from(data, body)
    return Message(
        channel_id=channel,
        sequence=seq,
        log_time=log_time,
        publish_time=pub_time,
        data=bytes(data[body + MESSAGE_FIELDS.size : end]),
    )


def inner_record(data: bytes, rec: Inner, where: str) -> McapRecord:
    """A Schema or Channel record stored inside a chunk, parsed by the mcap library."""
    opcode, body, end = rec
    parsed = parse_record(data, Span(opcode, body - HEAD.size, end - body), where)
    if parsed is None:
        raise DatasetError(f"{where}: unexpected record opcode {opcode:#x} in a chunk")
    return parsed


def next_chunk_start(buf: Buffer, after: int, limit: int | None = None) -> int | None:
    """Offset of the next plausible zstd Chunk record starting after byte ``after`` (and before
    ``limit``, default the end of ``buf``), or None."""
    data = buf if isinstance(buf, bytes | bytearray | mmap.mmap) else bytes(buf)
    stop = len(data) if limit is None else limit
    search_from = after + 1 + _SIGNATURE_OFFSET
    while True:
        hit = data.find(_CHUNK_SIGNATURE, search_from)
        start = hit - _SIGNATURE_OFFSET
        if hit < 0 or start >= stop:
            return None
        if start > after and data[start] == Opcode.CHUNK:
            return start
        search_from = hit + 1
