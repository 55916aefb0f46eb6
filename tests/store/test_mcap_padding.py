"""MCAP records may carry extra bytes after their fields (the spec's forward compatibility):
the structural check reads a padded Message Index and a padded Attachment as the healthy
records they are, and still catches a wrong CRC or an index that does not fit its record."""

from __future__ import annotations

import struct
import zlib

import numpy as np
import pytest
from mcap.opcode import Opcode
from mcap.records import Attachment

from phri_data.errors import DatasetError
from phri_data.store.mcapfile.check import attachment_crc_ok
from phri_data.store.mcapfile.chunk_check import _message_index
from phri_data.store.mcapfile.records import span_at

PAD = b"\x5a" * 7  # non-zero, so a CRC read from the record end is wrong


def _record(opcode: int, body: bytes) -> bytes:
    return struct.pack("<BQ", opcode, len(body)) + body


def _index(entries: list[tuple[int, int]], pad: bytes = b"", size: int | None = None) -> bytes:
    array = b"".join(struct.pack("<QQ", t, o) for t, o in entries)
    head = struct.pack("<HI", 3, len(array) if size is None else size)
    return _record(Opcode.MESSAGE_INDEX, head + array + pad)


@pytest.mark.parametrize("pad", [b"", PAD])
def test_a_message_index_with_or_without_padding_reads(pad: bytes) -> None:
    buf = _index([(10, 0), (20, 40)], pad) + b"\xff" * 5
    entries, end = _message_index(buf, "f.mcap", 0, channel=3)
    np.testing.assert_array_equal(entries, [[10, 0], [20, 40]])
    assert end == len(buf) - 5


def test_a_message_index_whose_array_overruns_its_record_is_malformed() -> None:
    buf = _index([(10, 0)], size=32)  # claims two entries, holds one
    with pytest.raises(DatasetError, match="message index at byte 0 is malformed"):
        _message_index(buf, "f.mcap", 0, channel=3)


def _attachment(data: bytes, pad: bytes = b"", corrupt: bool = False) -> tuple[bytes, Attachment]:
    name, media = b"myFile", b"application/octet-stream"
    fields = (
        struct.pack("<QQ", 1, 2)
        + struct.pack("<I", len(name))
        + name
        + struct.pack("<I", len(media))
        + media
        + struct.pack("<Q", len(data))
        + data
    )
    crc = zlib.crc32(fields) ^ (1 if corrupt else 0)
    record = _record(Opcode.ATTACHMENT, fields + struct.pack("<I", crc) + pad)
    return record, Attachment(1, 2, name.decode(), media.decode(), data)


@pytest.mark.parametrize("pad", [b"", PAD])
def test_an_attachment_crc_is_found_after_its_data_not_at_the_record_end(pad: bytes) -> None:
    buf, attachment = _attachment(b"hello world", pad)
    span = span_at(buf, 0)
    assert span is not None
    assert attachment_crc_ok(buf, span, attachment)


def test_a_wrong_attachment_crc_is_still_caught() -> None:
    buf, attachment = _attachment(b"hello world", PAD, corrupt=True)
    span = span_at(buf, 0)
    assert span is not None
    assert not attachment_crc_ok(buf, span, attachment)
