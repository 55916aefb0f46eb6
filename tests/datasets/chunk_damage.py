"""In-place damage to the chunk times and message indexes of an MCAP, keeping its size and CRCs.

Each function rewrites a few bytes of one chunk of a complete, indexed MCAP: the file still
parses, every CRC still matches (the Footer's summary CRC is recomputed), and no message is
touched, so only a check of the chunk times or message indexes against the messages finds it.
Each returns ``(chunk offset, what was written)`` for the assertions.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Callable
from pathlib import Path

_OP_MESSAGE_INDEX, _OP_CHUNK_INDEX = 0x07, 0x08
_FOOTER = struct.Struct("<QQI")
"""Footer body: summary start, summary offset start, summary CRC."""


def _chunk_indexes(data: bytearray) -> list[int]:
    """Body offsets of the ChunkIndex records in the summary, in order."""
    summary_start, offset_start, _ = _FOOTER.unpack_from(data, len(data) - 8 - _FOOTER.size)
    out, pos = [], summary_start
    while pos < offset_start:
        op, length = struct.unpack_from("<BQ", data, pos)
        if op == _OP_CHUNK_INDEX:
            out.append(pos + 9)
        pos += 9 + length
    return out


def _fix_summary_crc(data: bytearray) -> None:
    summary_start = _FOOTER.unpack_from(data, len(data) - 8 - _FOOTER.size)[0]
    crc_at = len(data) - 8 - 4
    struct.pack_into("<I", data, crc_at, zlib.crc32(data[summary_start:crc_at]))


def _a_chunk(data: bytearray, pick: int) -> tuple[int, int]:
    """(ChunkIndex body offset, chunk offset) of the ``pick``-th chunk with message indexes."""
    bodies = [b for b in _chunk_indexes(data) if _message_index_offsets(data, b)]
    body = bodies[pick % len(bodies)]
    return body, struct.unpack_from("<Q", data, body + 16)[0]


def _message_index_offsets(data: bytearray, body: int) -> dict[int, int]:
    """Channel id -> file offset of its MessageIndex, from the ChunkIndex at ``body``."""
    (n,) = struct.unpack_from("<I", data, body + 32)
    out, pos = {}, body + 36
    for _ in range(n // 10):
        ch, off = struct.unpack_from("<HQ", data, pos)
        out[ch] = off
        pos += 10
    return out


def shift_end_time(path: Path, pick: int = 1, by_ns: int = -9_000_000) -> tuple[int, int]:
    """Move one chunk's message_end_time (ChunkIndex and Chunk record) by ``by_ns``."""
    data = bytearray(path.read_bytes())
    body, chunk = _a_chunk(data, pick)
    end = struct.unpack_from("<Q", data, body + 8)[0] + by_ns
    struct.pack_into("<Q", data, body + 8, end)
    struct.pack_into("<Q", data, chunk + 9 + 8, end)
    _fix_summary_crc(data)
    path.write_bytes(bytes(data))
    return chunk, end


def shift_start_time(path: Path, pick: int = 1, by_ns: int = 1_000_000) -> tuple[int, int]:
    """Move one chunk's message_start_time (ChunkIndex and Chunk record) by ``by_ns``."""
    data = bytearray(path.read_bytes())
    body, chunk = _a_chunk(data, pick)
    start = struct.unpack_from("<Q", data, body)[0] + by_ns
    struct.pack_into("<Q", data, body, start)
    struct.pack_into("<Q", data, chunk + 9, start)
    _fix_summary_crc(data)
    path.write_bytes(bytes(data))
    return chunk, start


def _index_entries(data: bytearray, pick: int) -> tuple[int, int, int]:
    """(chunk offset, file offset of the first entry, entry count) of the chunk's largest
    MessageIndex."""
    body, chunk = _a_chunk(data, pick)
    offsets = _message_index_offsets(data, body)
    best = max(offsets.values(), key=lambda off: struct.unpack_from("<BQ", data, off)[1])
    op, length = struct.unpack_from("<BQ", data, best)
    assert op == _OP_MESSAGE_INDEX
    return chunk, best + 9 + 2 + 4, (length - 6) // 16


def shift_index_time(path: Path, pick: int = 1, by_ns: int = 1) -> tuple[int, int]:
    """Move the log time of one message index entry (the message keeps its own)."""
    data = bytearray(path.read_bytes())
    chunk, first, n = _index_entries(data, pick)
    at = first + 16 * (n // 2)
    t = struct.unpack_from("<Q", data, at)[0] + by_ns
    struct.pack_into("<Q", data, at, t)
    path.write_bytes(bytes(data))
    return chunk, t


def duplicate_index_entry(path: Path, pick: int = 1) -> tuple[int, int]:
    """Overwrite one message index entry with its predecessor: one message is listed twice
    and the next one not at all (counts and log times stay plausible)."""
    data = bytearray(path.read_bytes())
    chunk, first, n = _index_entries(data, pick)
    at = first + 16 * (n // 2)
    data[at : at + 16] = data[at - 16 : at]
    path.write_bytes(bytes(data))
    return chunk, struct.unpack_from("<Q", data, at + 8)[0]


DAMAGE: dict[str, Callable[[Path], tuple[int, int]]] = {
    "end-time": shift_end_time,
    "start-time": shift_start_time,
    "index-time": shift_index_time,
    "index-duplicate": duplicate_index_entry,
}
"""Every damage of this module, by name."""
