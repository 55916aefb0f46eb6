"""The one record walk (`walk.Walk`) on files damaged in known ways: what it delivers, what it
notes and where it goes on."""

from __future__ import annotations

import io
import itertools
import struct
from pathlib import Path

import pytest
from mcap.opcode import Opcode
from mcap.writer import CompressionType, Writer

from phri_data.store.mcapfile.check import check_mcap
from phri_data.store.mcapfile.records import MAGIC
from phri_data.store.mcapfile.recovery import recover_mcap
from phri_data.store.mcapfile.scan import scan_mcap
from phri_data.store.mcapfile.walk import Walk


def _small(compression: CompressionType) -> bytes:
    out = io.BytesIO()
    writer = Writer(out, chunk_size=200, compression=compression)
    writer.start(profile="ros2", library="test")
    schema = writer.register_schema("S", "ros2msg", b"int32 x")
    channel = writer.register_channel("/t", "cdr", schema)
    for i in range(30):
        writer.add_message(channel, i, bytes([i]) * 24, i)
    writer.add_metadata("m", {"k": "v"})
    writer.finish()  # type: ignore[no-untyped-call]
    return out.getvalue()


@pytest.fixture(scope="module")
def mcap() -> bytes:
    """A small valid MCAP: 30 messages in zstd chunks of a few, each chunk followed by its
    MessageIndex, a Metadata record, then the summary."""
    return _small(CompressionType.ZSTD)


def _records(buf: bytes | bytearray) -> list[tuple[int, int, int]]:
    return [(r.opcode, r.offset, r.end) for r in Walk(buf, "f")]


def _chunks(buf: bytes | bytearray) -> list[int]:
    return [o for op, o, _ in _records(buf) if op == Opcode.CHUNK]


def test_an_intact_file_is_walked_record_by_record_to_its_footer(mcap: bytes) -> None:
    records = _records(mcap)
    assert records[0] == (Opcode.HEADER, len(MAGIC), records[1][1])
    assert all(end == nxt for (_, _, end), (_, nxt, _) in itertools.pairwise(records))
    assert records[-1][0] == Opcode.FOOTER and records[-1][2] == len(mcap) - len(MAGIC)
    walk = Walk(mcap, "f")
    datas = [walk.open_chunk(r, lambda data, _: data) for r in walk if r.opcode == Opcode.CHUNK]
    assert len(datas) >= 3 and all(datas) and not walk.damage and walk.cut is None


def test_a_chunk_with_a_flipped_record_length_is_kept_by_its_own_lengths(mcap: bytes) -> None:
    bad = bytearray(mcap)
    chunk = _chunks(mcap)[1]
    bad[chunk + 3] ^= 0x40  # the record length grows by 4 MiB, past the end of the file
    walk = Walk(bytes(bad), "f")
    got = [
        (r.offset, r.framed, walk.open_chunk(r, lambda d, _: len(d)))
        for r in walk
        if r.opcode == Opcode.CHUNK
    ]
    assert [o for o, _, _ in got] == _chunks(mcap)  # every chunk found, none lost
    assert [(framed, n is not None) for o, framed, n in got if o == chunk] == [(False, True)]
    assert [d.problem for d in walk.damage] == [
        f"chunk at byte {chunk}: corrupt record length (chunk kept)"
    ]


def test_a_padded_chunk_is_framed_by_its_record_length(mcap: bytes) -> None:
    chunk = _chunks(mcap)[0]
    (length,) = struct.unpack_from("<Q", mcap, chunk + 1)
    end = chunk + 9 + length
    padded = bytearray(mcap[:end] + b"\x00" * 7 + mcap[end:])  # 7 bytes of forward-compat padding
    struct.pack_into("<Q", padded, chunk + 1, length + 7)
    walk = Walk(bytes(padded), "f")
    first = next(r for r in walk if r.opcode == Opcode.CHUNK)
    assert (first.end, first.framed) == (end + 7, True)
    assert walk.open_chunk(first, lambda d, _: len(d)) and not walk.damage


def test_a_corrupt_chunk_is_noted_and_the_walk_goes_on_after_it(mcap: bytes) -> None:
    bad = bytearray(mcap)
    chunk = _chunks(mcap)[1]
    bad[chunk + 70] ^= 0x01  # inside the compressed records
    walk = Walk(bytes(bad), "f")
    opened = [
        walk.open_chunk(r, lambda d, _: d) is not None for r in walk if r.opcode == Opcode.CHUNK
    ]
    assert opened.count(False) == 1 and len(opened) == len(_chunks(mcap))
    assert walk.chunks_lost == 1 and walk.damage[0].offset == chunk and not walk.halted


def _first_index(mcap: bytes) -> int:
    return next(o for op, o, _ in _records(mcap) if op == Opcode.MESSAGE_INDEX)


def test_a_record_with_a_corrupt_length_is_skipped_to_the_next_chunk(mcap: bytes) -> None:
    bad = bytearray(mcap)
    index = _first_index(mcap)
    struct.pack_into("<Q", bad, index + 1, 1 << 40)
    walk = Walk(bytes(bad), "f")
    offsets = [r.offset for r in walk]
    assert [d.problem for d in walk.damage] == [
        f"record at byte {index} has a corrupt length; skipped"
    ]
    assert walk.damage[0].resumed == _chunks(mcap)[1] and set(_chunks(mcap)) <= set(offsets)
    assert offsets[-1] == next(o for op, o, _ in _records(mcap) if op == Opcode.FOOTER)


def test_a_record_that_does_not_parse_is_stepped_over_when_its_framing_holds(mcap: bytes) -> None:
    walk = Walk(mcap, "f")
    index = _first_index(mcap)
    seen = []
    for r in walk:
        seen.append(r.offset)
        if r.offset == index:
            walk.record_failed(r, "bad index")
    assert seen == [o for _, o, _ in _records(mcap)]  # nothing after it was lost
    assert [(d.problem, d.chunk, d.resumed) for d in walk.damage] == [
        ("bad index", False, seen[seen.index(index) + 1])
    ]


def test_a_cut_off_file_ends_the_walk_at_the_record_it_cuts(mcap: bytes) -> None:
    chunk = _chunks(mcap)[2]
    walk = Walk(mcap[: chunk + 60], "f")
    assert [r.offset for r in walk][-1] < chunk
    assert walk.cut == chunk and not walk.damage


def test_lz4_chunks_are_read_by_every_user_of_the_walk(tmp_path: Path) -> None:
    src = tmp_path / "lz4.mcap"
    src.write_bytes(_small(CompressionType.LZ4))
    scan = scan_mcap(src)
    assert scan.complete and not scan.problems and len(scan.messages["/t"]) == 30
    assert scan.messages["/t"][7] == (7, bytes([7]) * 24)
    assert check_mcap(src.read_bytes(), "lz4").valid
    assert recover_mcap(src, tmp_path / "out.mcap").lossless
