"""Rebuild a damaged MCAP (a crashed recording, a flipped bit) into a valid, indexed file.

``recover_mcap(src, dst)`` reads ``src`` record by record from the start, as a crashed writer
left it (the one record walk, `walk.Walk`), and writes every message it can still read into
``dst`` with the ``mcap`` library's `Writer` (zstd chunks of 1 MiB, chunk and message indexes,
statistics, summary, footer):

* Header, Schemas, Channels, Metadata and Attachments are kept (Schemas and Channels also when
  they sit inside chunks); Schema and Channel ids are renumbered 1, 2, ... in order of first
  appearance, consistently for every message;
* a chunk whose data decompresses and matches its CRC-32 gives all its messages; a corrupt chunk
  is skipped and counted (``chunks_corrupt``), and a record whose length can no longer be
  trusted is skipped by resynchronising on the next zstd chunk (`records.next_chunk_start`);
* the readable prefix of a chunk cut off by the end of the file is kept too (its messages are
  counted in ``messages_unverified``: no CRC covers them);
* messages of a channel whose Channel record was lost are dropped (``messages_dropped``);
* the scan stops at DataEnd / the summary (a complete file), at the end of the data, or where
  nothing further can be resynchronised.

Messages keep their order, channel, sequence number, log and publish times and payload bytes.
``dst`` also gets a Metadata record ``mcap_recovery`` describing the rebuild (source name, bytes
read, chunks kept and lost, and ``lossless``: "true" when the source's data section was read to
its end with nothing damaged or dropped, e.g. a file whose only fault was its chunk times or
indexes), so a recovered file says so and `lost_data` tells whether it is complete. ``dst`` is
written atomically (temp name, fsync, rename) and ``src`` is only read. Independent of the
phri-data dataset layout: the viewer uses it on any truncated MCAP.
"""

from __future__ import annotations

import mmap
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    Channel,
    Header,
    McapRecord,
    Message,
    Metadata,
    Schema,
)
from mcap.writer import CompressionType, Writer

from phri_data import __version__
from phri_data.errors import DatasetError
from phri_data.store.atomic import atomic_path
from phri_data.store.mcapfile.records import (
    MAGIC,
    Buffer,
    Span,
    chunk_records,
    inner_record,
    message_at,
    parse_as,
    parse_record,
    partial_chunk_data,
)
from phri_data.store.mcapfile.walk import Record, Walk

RECOVERY_METADATA = "mcap_recovery"
"""Name of the Metadata record that `recover_mcap` adds to the files it writes."""


@dataclass(frozen=True)
class RecoveryReport:
    """What `recover_mcap` kept and lost. ``bytes_read``: end of the last record used."""

    source: Path
    destination: Path
    messages: int
    messages_unverified: int
    messages_dropped: int
    chunks_recovered: int
    chunks_corrupt: int
    bytes_read: int
    bytes_total: int
    source_complete: bool
    """The source ended with DataEnd/summary and nothing in it was damaged."""
    problems: tuple[str, ...] = ()

    @property
    def lossless(self) -> bool:
        """Every message of the source was read, verified and written (nothing was lost)."""
        return self.source_complete and not self.messages_dropped and not self.messages_unverified


def lost_data(metadata: Mapping[str, Mapping[str, str]]) -> bool:
    """True when an MCAP's Metadata records (name -> key -> value) say that `recover_mcap`
    rebuilt it from a source that lost data (files without the ``lossless`` key count as lossy)."""
    recovery = metadata.get(RECOVERY_METADATA)
    return recovery is not None and recovery.get("lossless") != "true"


@dataclass
class _Scan:
    """Everything readable from a source buffer, in file order."""

    header: Header | None = None
    schemas: dict[int, Schema] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)
    items: list[McapRecord] = field(default_factory=list)
    """Messages, Metadata and Attachments in file order."""
    unverified: int = 0
    chunks_ok: int = 0
    chunks_bad: int = 0
    bytes_read: int = 0
    reached_end: bool = False
    problems: list[str] = field(default_factory=list)


def recover_mcap(src: str | os.PathLike[str], dst: str | os.PathLike[str]) -> RecoveryReport:
    """Rebuild ``src`` into the valid MCAP ``dst`` (see module docstring).

    Raises DatasetError naming ``src`` when it cannot be read, is not an MCAP (no magic) or holds
    not even a Header; ``dst`` is then not created. ``dst`` must not be ``src``.
    """
    source, dest = Path(src), Path(dst)
    if source.resolve() == dest.resolve():
        raise DatasetError(f"{source}: recovery must write to another file")
    try:
        with source.open("rb") as f:
            size = os.fstat(f.fileno()).st_size
            if size == 0:
                raise DatasetError(f"{source}: empty file (0 bytes), nothing to recover")
            with mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
                scan = _salvage(buf, str(source))
    except OSError as err:
        raise DatasetError(f"{source}: cannot read: {err}") from err
    if scan.header is None:
        raise DatasetError(f"{source}: no readable MCAP Header, nothing to recover")
    counts = _write(scan, source, dest, size)
    return RecoveryReport(
        source=source,
        destination=dest,
        messages=counts[0],
        messages_unverified=scan.unverified,
        messages_dropped=counts[1],
        chunks_recovered=scan.chunks_ok,
        chunks_corrupt=scan.chunks_bad,
        bytes_read=scan.bytes_read,
        bytes_total=size,
        source_complete=scan.reached_end and not scan.problems,
        problems=tuple(scan.problems),
    )


def _salvage(buf: Buffer, where: str) -> _Scan:
    """Read every record that can be read from the MCAP in ``buf`` (raises only DatasetError)."""
    scan = _Scan()
    if len(buf) < len(MAGIC) or bytes(buf[: len(MAGIC)]) != MAGIC:
        raise DatasetError(f"{where}: not an MCAP file (no magic at the start)")
    walk = Walk(buf, where)
    for rec in walk:
        if rec.opcode == Opcode.CHUNK:
            found = walk.open_chunk(rec, lambda data, label: _chunk_items(data, label, True))
            if found is not None:
                for record in found:
                    _keep(record, scan)
                scan.chunks_ok += 1
                scan.bytes_read = rec.end
            continue
        try:
            done = _take(buf, rec, where, scan)
        except DatasetError as err:
            walk.record_failed(rec, str(err).removeprefix(f"{where}: "))
            continue
        scan.bytes_read = rec.end
        if done:
            scan.reached_end = True
            break
    scan.chunks_bad = walk.chunks_lost
    scan.problems = [d.problem for d in walk.damage]
    if walk.cut is not None:
        _tail(buf, walk.cut, where, scan)
    if not scan.reached_end and not scan.problems:
        scan.problems.append(f"ends after byte {len(buf)} without DataEnd or summary")
    return scan


def _take(buf: Buffer, rec: Record, where: str, scan: _Scan) -> bool:
    """Use one top-level record; True when the data section has ended."""
    op = rec.opcode
    if op in (Opcode.DATA_END, Opcode.FOOTER):
        return True
    span = Span(op, rec.offset, rec.end - rec.body)
    if op == Opcode.HEADER:
        scan.header = parse_as(buf, span, where, Header)
    elif op in (Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA, Opcode.ATTACHMENT):
        record = parse_record(buf, span, where)
        if record is not None:
            _keep(record, scan)
    elif op == Opcode.MESSAGE:
        scan.items.append(message_at(buf, rec.body, rec.end, where))
    elif op not in _INDEX_OPCODES:
        raise DatasetError(f"{where}: unknown record opcode {op:#x} at byte {rec.offset}")
    return False


_INDEX_OPCODES = frozenset(
    {
        Opcode.MESSAGE_INDEX,
        Opcode.CHUNK_INDEX,
        Opcode.ATTACHMENT_INDEX,
        Opcode.METADATA_INDEX,
        Opcode.STATISTICS,
        Opcode.SUMMARY_OFFSET,
    }
)


def _chunk_items(data: bytes, where: str, strict: bool) -> list[McapRecord]:
    """The Messages, Schemas and Channels inside decompressed chunk ``data``, in order."""
    out: list[McapRecord] = []
    for rec in chunk_records(data, where, strict=strict):
        if rec[0] == Opcode.MESSAGE:
            out.append(message_at(data, rec[1], rec[2], where))
        elif rec[0] in (Opcode.SCHEMA, Opcode.CHANNEL):
            out.append(inner_record(data, rec, where))
    return out


def _keep(record: McapRecord, scan: _Scan) -> None:
    if isinstance(record, Schema):
        scan.schemas.setdefault(record.id, record)
    elif isinstance(record, Channel):
        scan.channels.setdefault(record.id, record)
    elif isinstance(record, Message | Metadata | Attachment):
        scan.items.append(record)


def _tail(buf: Buffer, pos: int, where: str, scan: _Scan) -> None:
    """The record at ``pos`` runs past the end: keep the readable prefix of a cut-off chunk."""
    if buf[pos] != Opcode.CHUNK:
        scan.problems.append(f"truncated at byte {len(buf)} inside the record at {pos}")
        return
    scan.problems.append(f"truncated at byte {len(buf)} inside the chunk at byte {pos}")
    data = partial_chunk_data(buf, pos)
    try:
        found = _chunk_items(data, f"{where}: cut-off chunk at byte {pos}", False)
    except DatasetError:
        return
    messages = [r for r in found if isinstance(r, Message)]
    for record in found:
        _keep(record, scan)
    scan.unverified += len(messages)
    if messages:
        scan.bytes_read = len(buf)


def _lossless(scan: _Scan, dropped: int) -> bool:
    """The scan read the whole data section and nothing in it was damaged or dropped."""
    return scan.reached_end and not scan.problems and not scan.unverified and not dropped


def _write(scan: _Scan, source: Path, dest: Path, size: int) -> tuple[int, int]:
    """Write the scanned records to ``dest``; returns (messages written, messages dropped)."""
    header = scan.header
    if header is None:  # checked by the caller
        raise DatasetError(f"{source}: no readable MCAP Header")
    written = dropped = 0
    with atomic_path(dest) as tmp, tmp.open("wb") as f:
        writer = Writer(f, chunk_size=1 << 20, compression=CompressionType.ZSTD)
        writer.start(profile=header.profile, library=header.library)
        schema_ids = {
            old: writer.register_schema(s.name, s.encoding, s.data)
            for old, s in sorted(scan.schemas.items())
        }
        channel_ids = {}
        for old, ch in sorted(scan.channels.items()):
            if ch.schema_id and ch.schema_id not in schema_ids:
                continue  # its schema was lost: its messages cannot be decoded
            channel_ids[old] = writer.register_channel(
                ch.topic, ch.message_encoding, schema_ids.get(ch.schema_id, 0), dict(ch.metadata)
            )
        for item in scan.items:
            if isinstance(item, Message):
                new = channel_ids.get(item.channel_id)
                if new is None:
                    dropped += 1
                    continue
                writer.add_message(new, item.log_time, item.data, item.publish_time, item.sequence)
                written += 1
            elif isinstance(item, Metadata):
                writer.add_metadata(item.name, dict(item.metadata))
            elif isinstance(item, Attachment):
                writer.add_attachment(
                    item.create_time, item.log_time, item.name, item.media_type, item.data
                )
        writer.add_metadata(
            RECOVERY_METADATA,
            {
                "source": source.name,
                "source_bytes": str(size),
                "bytes_read": str(scan.bytes_read),
                "chunks_recovered": str(scan.chunks_ok),
                "chunks_corrupt": str(scan.chunks_bad),
                "messages": str(written),
                "messages_unverified": str(scan.unverified),
                "lossless": str(_lossless(scan, dropped)).lower(),
                "recovered_by": f"phri-data {__version__}",
            },
        )
        writer.finish()  # type: ignore[no-untyped-call]
    return written, dropped
