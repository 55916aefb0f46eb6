"""Fault-tolerant access to MCAP records in an in-memory buffer (``bytes`` or an ``mmap``).

The shared layer below `check` (verify), `recovery` (repair, the viewer) and
`decode` (regenerating tables). Records are parsed with the ``mcap`` library's own record
classes; what this module adds is bounds checking and error containment for untrusted bytes:

* `guard` turns every decoding failure (a truncated record, a bad length or UTF-8 string, corrupt
  zstd data, a CRC mismatch) into a `DatasetError` naming the file and byte offset, so callers
  only ever see `PhriDataError`;
* `chunk_data` decompresses a Chunk record and checks its CRC-32, refusing sizes above
  `MAX_CHUNK_BYTES` before allocating anything;
* `chunk_records` walks the records inside a decompressed chunk without building one Python
  object per message (offsets only), which keeps `phri dataset verify` near disk speed;
* `next_chunk_start` finds the next plausible zstd Chunk record after damage (resynchronises a
  sequential scan whose record lengths can no longer be trusted).

Offsets are bytes from the start of the file; a record at ``offset`` has its 1-byte opcode there,
its u64 body length at ``offset + 1`` and its body at ``offset + 9`` (MCAP spec v0).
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
}


class TruncatedRecordError(DatasetError):
    """A record that runs past the end of the buffer (a cut-off file, or a corrupt length)."""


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


def read_chunk(buf: Buffer, offset: int, where: str) -> tuple[Chunk, int]:
    """The Chunk record at ``offset`` and the offset just after it, trusting the chunk's own
    field lengths rather than the record length (so a flipped bit in the record length does not
    lose the chunk: its CRC still vouches for the data). TruncatedRecordError if the chunk runs past
    the end of ``buf``; DatasetError if it is not a Chunk or does not parse."""
    if offset + HEAD.size > len(buf) or buf[offset] != Opcode.CHUNK:
        raise DatasetError(f"{where}: no chunk record at byte {offset}")
    body = offset + HEAD.size
    end = len(buf) + 1
    if body + 32 <= len(buf):  # start, end, size (u64 each), crc, compression length (u32)
        (name_len,) = struct.unpack_from("<I", buf, body + 28)
        if body + 32 + name_len + 8 <= len(buf):
            (data_len,) = struct.unpack_from("<Q", buf, body + 32 + name_len)
            end = body + 32 + name_len + 8 + data_len
    if end > len(buf):
        raise TruncatedRecordError(f"{where}: chunk at byte {offset} runs past the end")
    stream = ReadDataStream(io.BufferedReader(BufferStream(memoryview(buf)[body:end])))
    with guard(f"{where}: chunk at byte {offset}"):
        chunk = Chunk.read(stream)
    return chunk, end


def chunk_data(chunk: Chunk, where: str) -> bytes:
    """The uncompressed records of a Chunk, CRC-32 checked (when the chunk has one).

    Raises DatasetError for an unsupported compression, a size above `MAX_CHUNK_BYTES`,
    corrupt compressed data, a size that differs from the record's, or a CRC mismatch.
    """
    if chunk.uncompressed_size > MAX_CHUNK_BYTES:
        raise DatasetError(f"{where}: chunk claims {chunk.uncompressed_size} bytes (corrupt?)")
    if chunk.compression == "zstd":
        with guard(f"{where}: zstd"):
            declared = zstandard.frame_content_size(chunk.data)
            if declared > MAX_CHUNK_BYTES:
                raise DatasetError(f"{where}: zstd frame claims {declared} bytes (corrupt?)")
            data = zstandard.ZstdDecompressor().decompress(
                chunk.data, max_output_size=chunk.uncompressed_size
            )
    elif chunk.compression == "":
        data = bytes(chunk.data)
    else:
        raise DatasetError(f"{where}: unsupported chunk compression {chunk.compression!r}")
    if len(data) != chunk.uncompressed_size:
        raise DatasetError(
            f"{where}: chunk holds {len(data)} bytes, its record says {chunk.uncompressed_size}"
        )
    if chunk.uncompressed_crc and zlib.crc32(data) != chunk.uncompressed_crc:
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


@dataclass(frozen=True)
class Inner:
    """A record inside a decompressed chunk: opcode, body offset and body length in the chunk."""

    opcode: int
    body: int
    length: int


def chunk_records(data: bytes, where: str, strict: bool = True) -> Iterator[Inner]:
    """Every record inside decompressed chunk ``data``, in order.

    ``strict``: a record running past the end raises DatasetError; otherwise the walk stops there
    (for the readable prefix of a partial chunk).
    """
    pos, n = 0, len(data)
    while pos < n:
        if pos + HEAD.size > n:
            if strict:
                raise DatasetError(f"{where}: chunk ends inside a record head at byte {pos}")
            return
        opcode, length = HEAD.unpack_from(data, pos)
        end = pos + HEAD.size + length
        if end > n:
            if strict:
                raise DatasetError(f"{where}: record at chunk byte {pos} runs past the chunk")
            return
        yield Inner(opcode, pos + HEAD.size, length)
        pos = end


def message_at(data: Buffer, rec: Inner, where: str) -> tuple[int, int, int, int, bytes]:
    """(channel id, sequence, log time, publish time, payload) of a Message record."""
    if rec.length < MESSAGE_FIELDS.size:
        raise DatasetError(f"{where}: message record of {rec.length} bytes is too short")
    channel, seq, log_time, pub_time = MESSAGE_FIELDS.unpack_from(data, rec.body)
    payload = bytes(data[rec.body + MESSAGE_FIELDS.size : rec.body + rec.length])
    return channel, seq, log_time, pub_time, payload


def inner_record(data: bytes, rec: Inner, where: str) -> McapRecord:
    """A Schema or Channel record stored inside a chunk, parsed by the mcap library."""
    span = Span(rec.opcode, rec.body - HEAD.size, rec.length)
    parsed = parse_record(data, span, where)
    if parsed is None:
        raise DatasetError(f"{where}: unexpected record opcode {rec.opcode:#x} in a chunk")
    return parsed


def as_message(fields: tuple[int, int, int, int, bytes]) -> Message:
    """A `mcap.records.Message` from `message_at`'s tuple."""
    channel, seq, log_time, pub_time, payload = fields
    return Message(
        channel_id=channel, sequence=seq, log_time=log_time, publish_time=pub_time, data=payload
    )


def next_chunk_start(buf: Buffer, after: int) -> int | None:
    """Offset of the next plausible zstd Chunk record starting after byte ``after``, or None."""
    data = buf if isinstance(buf, bytes | bytearray | mmap.mmap) else bytes(buf)
    search_from = after + 1 + _SIGNATURE_OFFSET
    while True:
        hit = data.find(_CHUNK_SIGNATURE, search_from)
        if hit < 0:
            return None
        start = hit - _SIGNATURE_OFFSET
        if start > after and data[start] == Opcode.CHUNK:
            return start
        search_from = hit + 1
