"""The one walk over an MCAP's records, in file order, that goes on after damage.

`Walk` is what `scan` (the viewer), `check` (verify's look at the data section), `recovery`
(repair) and, through `scan`, `decode` read a file with. Iterating it gives every top-level
record as a `Record` (opcode and offsets, nothing parsed): on the happy path that is one
``struct.unpack_from`` per record and no copy. What it does about damage:

* a record whose length runs past the end (a corrupt length, or the cut-off tail of a crashed
  recording): the walk resynchronises on the next zstd Chunk record (`records.next_chunk_start`)
  and notes the skipped record in `Walk.damage`; with nothing to resynchronise on it stops and
  `Walk.cut` names the record (its readable prefix is the caller's to salvage);
* a Chunk record is located by its record length when a plausible record follows it (this
  keeps padded chunks, MCAP's forward-compatible extra bytes), else by the chunk's own field
  lengths (a flipped bit in the record length does not lose a chunk its CRC still vouches for);
* `Walk.open_chunk` decompresses a chunk, checks its CRC and hands the records to the caller's
  parser; any failure is noted and the walk goes on after the chunk (or resynchronises when
  its record length was not trusted);
* `Walk.record_failed` is how a caller reports a top-level record it could not parse: noted,
  and the walk goes on after it when a plausible record follows, else resynchronises.

Nothing here raises for damaged bytes; every problem is one line in `Walk.damage`, in file
order, offsets counted from the start of the file.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Final, TypeVar

import zstandard
from mcap.opcode import Opcode

from phri_data.errors import DatasetError
from phri_data.store.mcapfile.records import (
    CHUNK_HEAD,
    HEAD,
    MAGIC,
    Buffer,
    decompress,
    guard,
    next_chunk_start,
)

KNOWN_OPCODES: Final = frozenset(range(0x01, 0x10))
"""The record opcodes of MCAP spec v0 (Header 0x01 ... DataEnd 0x0F)."""
_U32: Final = struct.Struct("<I")
_U64: Final = struct.Struct("<Q")

T = TypeVar("T")


@dataclass(frozen=True, slots=True)
class Record:
    """One top-level record: opcode, offset of its opcode byte, offset just after it.

    ``framed``: the record length agrees with where the record ends (False only for a Chunk
    located by its own field lengths because its record length is corrupt)."""

    opcode: int
    offset: int
    end: int
    framed: bool = True

    @property
    def body(self) -> int:
        """Offset of the record body."""
        return self.offset + HEAD.size


@dataclass(frozen=True, slots=True)
class Damage:
    """One problem met by a walk: where, what (one line), whether it cost a whole chunk, and
    where the walk went on (None: it stopped there)."""

    offset: int
    problem: str
    chunk: bool
    resumed: int | None


class Walk:
    """The records of the MCAP in ``buf`` from ``start`` (just after the magic) to ``end``
    (default the end of ``buf``), in file order; see the module docstring.

    ``where`` names the file in the problems noted (without that prefix). One walk is one
    pass; it holds a zstd decompressor of its own (a walk is not shared between threads).
    """

    def __init__(
        self, buf: Buffer, where: str, start: int = len(MAGIC), end: int | None = None
    ) -> None:
        self.buf = buf
        self.where = where
        self.end = len(buf) if end is None else end
        self.damage: list[Damage] = []
        self.cut: int | None = None
        """Offset of the record that runs past the end, where the walk stopped (else None)."""
        self._next: int | None = start
        self._zstd = zstandard.ZstdDecompressor()

    @property
    def halted(self) -> bool:
        """The walk stopped at damage it could not resynchronise after."""
        return bool(self.damage) and self.damage[-1].resumed is None

    @property
    def chunks_lost(self) -> int:
        """Chunks whose records the walk could not deliver (corrupt or skipped)."""
        return sum(d.chunk for d in self.damage)

    def __iter__(self) -> Iterator[Record]:
        buf, n, unpack = self.buf, self.end, HEAD.unpack_from
        while self._next is not None:
            pos = self._next
            if pos + 9 > n:
                if pos < n:
                    self.cut = pos
                return
            op, length = unpack(buf, pos)
            end = pos + 9 + length
            if op == Opcode.CHUNK:
                rec = self._chunk_at(pos, end)
                if rec is None:
                    continue
            elif end > n:
                self._past_end(pos, f"record at byte {pos} has a corrupt length; skipped", False)
                continue
            else:
                rec = Record(op, pos, end)
            self._next = rec.end if op != Opcode.FOOTER else None  # the closing magic follows
            yield rec

    def record_failed(self, rec: Record, problem: str) -> None:
        """``rec`` does not parse (``problem``): note it and go on after it when a plausible
        record follows it (only its content is damaged), else resynchronise."""
        chunk = rec.opcode == Opcode.CHUNK
        if rec.framed and self._plausible(rec.end):
            self._note(rec.offset, problem, chunk, rec.end)
        else:
            self._resync(rec.offset, problem, chunk)

    def open_chunk(self, rec: Record, parse: Callable[[bytes, str], T]) -> T | None:
        """``parse(records, where)`` of the decompressed, CRC-checked records of the Chunk
        ``rec`` (``where`` names the file and the chunk, for DatasetErrors); None (and the
        problem noted) when they cannot be had or ``parse`` raises a decoding error."""
        label = f"{self.where}: chunk at byte {rec.offset}"
        try:
            with guard(label):
                result = parse(self._chunk_data(rec, label), label)
        except DatasetError as err:
            problem = str(err).removeprefix(f"{self.where}: ")
            if rec.framed:
                self._note(rec.offset, problem, True, rec.end)
            else:
                self._resync(rec.offset, problem, chunk=True)
            return None
        if not rec.framed:
            kept = f"chunk at byte {rec.offset}: corrupt record length (chunk kept)"
            self._note(rec.offset, kept, False, rec.end)
        return result

    # ----------------------------------------------------------------------------- internals

    def _chunk_data(self, rec: Record, label: str) -> bytes:
        buf, body = self.buf, rec.body
        _, _, size, crc = CHUNK_HEAD.unpack_from(buf, body)
        (name_len,) = _U32.unpack_from(buf, body + CHUNK_HEAD.size)
        at = body + CHUNK_HEAD.size + 4 + name_len
        compression = bytes(buf[at - name_len : at]).decode("utf-8")
        (data_len,) = _U64.unpack_from(buf, at)
        if at + 8 + data_len > rec.end:
            raise DatasetError(f"{label}: its fields run past the record")
        with memoryview(buf) as view:
            payload = view[at + 8 : at + 8 + data_len]
            try:
                return decompress(compression, payload, size, crc, label, self._zstd)
            finally:
                payload.release()

    def _chunk_at(self, pos: int, record_end: int) -> Record | None:
        """The Chunk record at ``pos``, ending at ``record_end`` by its record length: see the
        module docstring for which end is believed; None when it runs past the end."""
        fields_end = self._chunk_fields_end(pos)
        if fields_end == record_end and record_end <= self.end:
            return Record(Opcode.CHUNK, pos, record_end)
        ends = [(e, e == record_end) for e in (record_end, fields_end) if e is not None]
        fits = [(e, framed) for e, framed in ends if e <= self.end]
        for e, framed in fits:
            if self._plausible(e):
                return Record(Opcode.CHUNK, pos, e, framed)
        if fits:
            e, framed = fits[0]
            return Record(Opcode.CHUNK, pos, e, framed)
        problem = f"chunk at byte {pos}: its lengths run past byte {self.end}; skipped"
        self._past_end(pos, problem, True)
        return None

    def _chunk_fields_end(self, pos: int) -> int | None:
        """Where the chunk at ``pos`` ends by its compression and records lengths (None when
        those fields are not inside the walk)."""
        body, n = pos + 9, self.end
        if body + CHUNK_HEAD.size + 4 > n:
            return None
        (name_len,) = _U32.unpack_from(self.buf, body + CHUNK_HEAD.size)
        at = body + CHUNK_HEAD.size + 4 + int(name_len)
        if at + 8 > n:
            return None
        (data_len,) = _U64.unpack_from(self.buf, at)
        return at + 8 + int(data_len)

    def _plausible(self, at: int) -> bool:
        """A record of a known opcode that fits starts at ``at`` (or the walk ends there)."""
        if at == self.end:
            return True
        if at + 9 > self.end:
            return False
        op, length = HEAD.unpack_from(self.buf, at)
        return op in KNOWN_OPCODES and at + 9 + length <= self.end

    def _past_end(self, pos: int, problem: str, chunk: bool) -> None:
        """The record at ``pos`` runs past the end: resynchronise, or stop with `cut` set."""
        target = next_chunk_start(self.buf, pos, self.end)
        if target is None:
            self.cut, self._next = pos, None
        else:
            self._note(pos, problem, chunk, target)

    def _resync(self, pos: int, problem: str, chunk: bool) -> None:
        self._note(pos, problem, chunk, next_chunk_start(self.buf, pos, self.end))

    def _note(self, pos: int, problem: str, chunk: bool, resume: int | None) -> None:
        self.damage.append(Damage(pos, problem, chunk, resume))
        self._next = resume
