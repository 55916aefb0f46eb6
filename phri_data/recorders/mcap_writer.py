"""Chunked MCAP writer of one session (profile ``ros2``, CDR messages, zstd chunks of ~1 MiB).

File layout (MCAP spec v0): magic, Header, every Schema and Channel of `TOPICS` but the
`DEFERRED_TOPICS` (in the data section, outside chunks, so a truncated file still describes its
channels), Metadata "session", Attachment "config.json", then Chunks each followed by its
MessageIndex records (a deferred topic's Channel record comes between two chunks, before its
first message: a session without feedback has the channels and layout of format 2.0.0, only
its ``format_version`` metadata differing); `close` adds
DataEnd, the summary (Schemas, Channels, Statistics, ChunkIndexes, AttachmentIndex,
MetadataIndex, SummaryOffsets), Footer and magic.

Hot path: no Python object per message. One (N, W) uint8 array holds, per 1 kHz sample, the
four complete Message records of /joint_states, /ee_pose, /human/wrench and /human/joint_torque,
patched column-wise through strided views (`phri_data.schema.cdr.FixedLayout`); the /tf record
of every ``tf_decimation``-th sample (by absolute time) is spliced in after its sample, so the
1 kHz streams are in log_time order across channels too. A chunk is cut once it holds >= 1 MiB
uncompressed and on every `flush`; after `flush` returns everything written is in the OS (a
SIGKILL loses nothing before it). Everything written is hashed as it is written (`sha256`), so
the file is never re-read for its checksum. No wall clock anywhere: identical input, identical
bytes.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import IO, Protocol

import numpy as np
import zstandard
from mcap.opcode import Opcode
from mcap.records import (
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    MetadataIndex,
)
from numpy.typing import ArrayLike, NDArray

from phri_data import __version__
from phri_data.errors import RecorderError, SchemaError
from phri_data.faults import NO_FAULTS, Faults, Stage
from phri_data.recorders.mcap_chunks import (
    CHUNK_TARGET_BYTES,
    MESSAGE_HEAD,
    PendingChunk,
    RecordTemplate,
    file_preamble,
    serialise,
    summary_section,
)
from phri_data.schema import cdr, topics
from phri_data.schema.advice import AdviceRecord
from phri_data.schema.feedback import ComparisonRecord, DemonstrationRecord, EStopRecord, Feedback
from phri_data.schema.feedback_codec import feedback_message
from phri_data.schema.records import (
    EventRecord,
    HandBlock,
    PlanRecord,
    StepBlock,
    ThetaRecord,
    check_arrays,
)
from phri_data.schema.topics import DEFERRED_TOPICS, TOPICS, WORLD_FRAME, JointOrigin

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
LIBRARY = f"phri-data {__version__}"
_STEP_TOPICS = ("/joint_states", "/ee_pose", "/human/wrench", "/human/joint_torque")


class JointQuaternionSource(Protocol):
    """Anything with `ArmKinematics.joint_quaternions`: qs (N, 7) rad -> (N, 7, 4) xyzw."""

    def joint_quaternions(self, qs: F64) -> F64: ...


ZSTD_LEVEL = -3
"""zstd level of the chunks: ~970 MB/s on pHRI streams, 4 % larger than level 1 at twice its
speed (level 1: ~500 MB/s, level 3: ~250 MB/s; measured on recorded sessions)."""


class SessionMcapWriter:
    """Write one session MCAP; ``with SessionMcapWriter(...) as w:`` or `open` ... `close`.

    ``urdf``: text for /robot_description. ``joint_names`` (7,) in q order. ``joint_origins``:
    `ArmKinematics.joint_origins` (movable joints in q order, then the fixed ones). ``metadata``:
    session facts (Metadata record "session", keys sorted). ``config_json``: the resolved config
    (attachment "config.json", application/json). /tf is written for the samples with
    ``t_ns % (tf_decimation * 1 ms) == 0``, rotations from ``kinematics`` unless `write_steps`
    is given them. The file must not exist (never overwritten); times are sim ns >= 0.
    ``faults``: the stages ``mcap-chunk`` (each `flush`) and ``mcap-closed`` (`phri_data.faults`).
    """

    def __init__(
        self,
        path: str | os.PathLike[str],
        *,
        urdf: str,
        joint_names: Sequence[str],
        joint_origins: Sequence[JointOrigin],
        metadata: Mapping[str, str],
        config_json: bytes,
        tf_decimation: int = 10,
        kinematics: JointQuaternionSource | None = None,
        compression_level: int = ZSTD_LEVEL,
        faults: Faults = NO_FAULTS,
    ) -> None:
        self.path = Path(path)
        self._faults = faults
        if tf_decimation < 1:
            raise RecorderError(f"{self.path}: tf_decimation must be >= 1, got {tf_decimation}")
        self.urdf, self.joint_names = urdf, tuple(joint_names)
        self.joint_origins = tuple(joint_origins)
        bad = [
            (k, v) for k, v in metadata.items() if not (isinstance(k, str) and isinstance(v, str))
        ]
        if bad:
            raise RecorderError(f"{self.path}: session metadata must map str to str, got {bad[0]}")
        self.metadata = dict(sorted(metadata.items()))
        try:
            json.loads(config_json)
        except ValueError as err:
            raise RecorderError(f"{self.path}: config_json is not JSON: {err}") from err
        self.config_json, self.kinematics = bytes(config_json), kinematics
        self.tf_decimation = tf_decimation
        self._zstd = zstandard.ZstdCompressor(level=compression_level, threads=0)
        self._channel = {t.name: i + 1 for i, t in enumerate(TOPICS)}
        self._count = dict.fromkeys(self._channel.values(), 0)
        self._registered: set[str] = set()  # topics whose Channel record is written
        self._last_t = dict.fromkeys(self._channel.values(), 0)
        self._f: IO[bytes] | None = None
        self._out: _ChunkFile | None = None
        self._sha256 = ""
        self._closed = False
        self._meta_indexes: list[MetadataIndex] = []
        self._att_indexes: list[AttachmentIndex] = []
        self._fixed_templates: dict[str, RecordTemplate] = {}
        self._reset_pending()
        movable = [o for o in self.joint_origins if o.movable]
        if len(movable) != len(self.joint_names):
            raise RecorderError(
                f"{self.path}: {len(movable)} movable joint origins for "
                f"{len(self.joint_names)} joint names"
            )
        layouts = (
            cdr.joint_state_layout(self.joint_names),
            cdr.pose_stamped_layout(WORLD_FRAME),
            cdr.wrench_stamped_layout(WORLD_FRAME),
            cdr.joint_state_layout(self.joint_names, fields=("effort",)),
        )
        self._parts: list[RecordTemplate] = []
        for name, layout in zip(_STEP_TOPICS, layouts, strict=True):
            column = sum(len(p.template) for p in self._parts)
            self._parts.append(RecordTemplate(self._channel[name], layout, column))
        self._row = np.frombuffer(b"".join(p.template for p in self._parts), np.uint8)
        tf_layout = cdr.tf_message_layout([(o.parent_link, o.child_link, o.xyz_m) for o in movable])
        self._tf = RecordTemplate(self._channel["/tf"], tf_layout, 0)
        self._tf_row = np.frombuffer(self._tf.template, np.uint8)

    # ------------------------------------------------------------------ lifecycle

    def open(self) -> SessionMcapWriter:
        """Create the file: header, schemas, channels, metadata, attachment, t=0 messages."""
        if self._f is not None or self._closed:
            raise RecorderError(f"{self.path}: writer was already opened")
        try:
            self._f = open(self.path, "xb")  # noqa: SIM115 (closed by close())
        except OSError as err:
            raise RecorderError(f"cannot create session file {self.path}: {err}") from err
        self._out = _ChunkFile(self._f, self._zstd, self.path, self._faults)
        self._registered = set(self._channel) - DEFERRED_TOPICS
        preamble_ids = {name: self._channel[name] for name in sorted(self._registered)}
        pre = file_preamble(preamble_ids, self.metadata, self.config_json, LIBRARY)
        self._schemas, self._channels = pre.schemas, list(pre.channels)
        self._meta_indexes.append(pre.metadata_index)
        self._att_indexes.append(pre.attachment_index)
        self._emit(pre.data)
        self._add_all(topics.static_messages(self.urdf, self.joint_origins))
        self.flush()
        return self

    def __enter__(self) -> SessionMcapWriter:
        return self.open() if self._f is None else self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def flush(self) -> None:
        """Write the pending chunk and its message indexes; flush the OS buffer (no fsync)."""
        self._cut_chunk()
        self._out_file().flushed()

    def close(self) -> None:
        """Final chunk, DataEnd, summary, Footer and magic; fsync; close. Idempotent."""
        if self._f is None:
            self._closed = True
            return
        self._cut_chunk()
        self._emit(serialise(DataEnd(data_section_crc=0)))
        out = self._out_file()
        out.write(self._summary(out.position, out.chunk_indexes))
        f, self._f, self._out, self._closed = self._f, None, None, True
        f.flush()
        os.fsync(f.fileno())
        f.close()
        self._sha256 = out.sha.hexdigest()
        self._faults.reach(Stage.MCAP_CLOSED, self.path)

    def abandon(self) -> None:
        """Stop without a summary (the session failed): what was written is left as a crashed
        recording would leave it (`phri dataset repair` recovers it). Idempotent."""
        if self._f is None:
            self._closed = True
            return
        f, self._f, self._out, self._closed = self._f, None, None, True
        try:
            f.flush()
        finally:
            f.close()

    @property
    def sha256(self) -> str:
        """Hex sha256 of the file, once `close` has returned (hashed as written)."""
        if not self._sha256:
            raise RecorderError(f"{self.path}: the sha256 is known once the writer is closed")
        return self._sha256

    @property
    def message_counts(self) -> dict[str, int]:
        """Messages written so far, per topic."""
        return {name: self._count[ch] for name, ch in self._channel.items()}

    # ------------------------------------------------------------------ writes

    def write_steps(self, block: StepBlock, tf_quat_xyzw: F64 | None = None) -> None:
        """All 1 kHz streams of ``block`` (N samples, strictly increasing t_ns) plus /tf.

        ``tf_quat_xyzw``: movable-joint rotations, (N, 7, 4) or (N_tf, 7, 4) for just the /tf
        samples, xyzw; computed by ``kinematics`` when None.
        """
        self._file()
        check_arrays(block, str(self.path))
        n, t = len(block), block.t_ns.astype(np.int64)
        if n > 1 and not (np.diff(t) > 0).all():
            i = int(np.argmin(np.diff(t) > 0))
            raise SchemaError(
                f"{self.path}: StepBlock.t_ns must increase strictly; "
                f"t_ns[{i}]={t[i]}, t_ns[{i + 1}]={t[i + 1]}"
            )
        if n == 0:
            return
        tf_idx = np.flatnonzero(t % (self.tf_decimation * 1_000_000) == 0)
        quats = self._tf_quats(block, tf_idx, tf_quat_xyzw)
        for part in self._parts:
            self._check_time(part.channel, int(t[0]), int(t[-1]), _STEP_TOPICS[0])
        if tf_idx.size:
            self._check_time(self._tf.channel, int(t[tf_idx[0]]), int(t[tf_idx[-1]]), "/tf")
        per_row = self._row.size + self._tf_row.size / self.tf_decimation
        lo = 0
        while lo < n:  # slices that fill the pending chunk up to ~CHUNK_TARGET_BYTES
            room = CHUNK_TARGET_BYTES - self._pending.size
            hi = min(n, lo + max(1, math.ceil(room / per_row)))
            k0, k1 = np.searchsorted(tf_idx, [lo, hi])
            self._steps_slice(block, lo, hi, tf_idx[k0:k1] - lo, quats[k0:k1])
            if self._pending.size >= CHUNK_TARGET_BYTES:
                self._cut_chunk()
            lo = hi

    def write_hand(self, block: HandBlock) -> None:
        """/human/hand_measured, /human/hand_predicted per hand sample (block-encoded) and
        /human/hand_horizon at 10 Hz."""
        self._file()
        for topic_name, layout, values in topics.hand_fixed_streams(block):
            self._add_fixed(topic_name, layout, values)
        self._add_all(topics.hand_horizon_messages(block))

    def write_plan(self, rec: PlanRecord) -> None:
        """/plan + /plan/joint_trajectory, or /plan/deformed + its joint trajectory."""
        self._add_all(topics.plan_messages(rec, self.joint_names))

    def write_theta(self, rec: ThetaRecord) -> None:
        """/learner/theta: θ̂ (F,) as a Float64MultiArray."""
        self._add_all([topics.theta_message(rec)])

    def write_event(self, rec: EventRecord) -> None:
        """/events: compact JSON ``{"kind", "t_ns", **detail}`` with sorted keys."""
        self._add_all([topics.event_message(rec)])

    def write_advice(self, rec: AdviceRecord) -> None:
        """/human/advice: an option learner's advice as compact JSON with sorted keys."""
        self._add_all([topics.advice_message(rec)])

    def write_comparison(self, rec: ComparisonRecord) -> None:
        """/human/comparison at the answer's time (t_ns + response_time_ns): JSON of the record
        (`phri_data.schema.feedback_codec`)."""
        self._add_feedback(rec)

    def write_demonstration(self, rec: DemonstrationRecord) -> None:
        """/human/demonstration at t_end_ns: JSON of the record."""
        self._add_feedback(rec)

    def write_estop(self, rec: EStopRecord) -> None:
        """/human/estop at t_ns: JSON of the record."""
        self._add_feedback(rec)

    def _add_feedback(self, rec: Feedback) -> None:
        try:
            message = feedback_message(rec)
        except SchemaError as err:
            raise SchemaError(f"{self.path}: {err}") from err
        self._add_all([message])

    # ------------------------------------------------------------------ internals

    def _tf_quats(self, block: StepBlock, tf_idx: NDArray[np.intp], given: F64 | None) -> F64:
        m = len(self._tf.layout.slots["stamp"].offsets)
        if given is None:
            if self.kinematics is None:
                raise RecorderError(f"{self.path}: write_steps needs tf_quat_xyzw or kinematics")
            return np.asarray(self.kinematics.joint_quaternions(block.q_rad[tf_idx]), np.float64)
        q = np.asarray(given, dtype=np.float64)
        if q.shape == (len(block), m, 4):
            return q[tf_idx]
        if q.shape != (tf_idx.size, m, 4):
            raise SchemaError(
                f"{self.path}: tf_quat_xyzw must be ({len(block)}, {m}, 4) or "
                f"({tf_idx.size}, {m}, 4), got {q.shape}"
            )
        return q

    def _steps_slice(
        self, b: StepBlock, lo: int, hi: int, tf_idx: NDArray[np.intp], quats: F64
    ) -> None:
        """Append samples lo:hi (tf_idx relative to lo) to the pending chunk."""
        t = b.t_ns[lo:hi].astype(np.int64)
        n, w, w_tf, n_tf = hi - lo, self._row.size, self._tf_row.size, tf_idx.size
        rows = np.empty((n, w), np.uint8)
        rows[:] = self._row
        values = (
            {
                "stamp": t,
                "position": b.q_rad[lo:hi],
                "velocity": b.qd_rad_s[lo:hi],
                "effort": b.tau_cmd_Nm[lo:hi],
            },
            {
                "stamp": t,
                "position": b.ee_pos_world_m[lo:hi],
                "orientation": b.ee_quat_world_xyzw[lo:hi],
            },
            {"stamp": t, "wrench": b.wrench_ee_N[lo:hi]},
            {"stamp": t, "effort": b.tau_human_Nm[lo:hi]},
        )
        # byte offset of sample i's row in this slice: i rows + the /tf records before it
        row_offset = np.arange(n) * w + np.searchsorted(tf_idx, np.arange(n)) * w_tf
        for part, vals in zip(self._parts, values, strict=True):
            part.patch(rows, self._count[part.channel], t, vals)
            self._index_add(part.channel, t, row_offset + part.column)
        tf_rows = np.empty((n_tf, w_tf), np.uint8)
        if n_tf:
            tf_rows[:] = self._tf_row
            t_tf = t[tf_idx]
            self._tf.patch(
                tf_rows, self._count[self._tf.channel], t_tf, {"stamp": t_tf, "rotation": quats}
            )
            self._index_add(self._tf.channel, t_tf, (tf_idx + 1) * w + np.arange(n_tf) * w_tf)
        self._pending.append(*_interleaved(rows, tf_rows, tf_idx))

    def _file(self) -> IO[bytes]:
        if self._f is None:
            state = "closed" if self._closed else "not open (call open())"
            raise RecorderError(f"{self.path}: session writer is {state}")
        return self._f

    def _out_file(self) -> _ChunkFile:
        self._file()
        if self._out is None:
            raise RecorderError(f"{self.path}: session writer is not open")
        return self._out

    def _emit(self, data: bytes) -> None:
        self._out_file().write(data)

    def _reset_pending(self) -> None:
        self._pending = PendingChunk()

    def _check_time(self, channel: int, t_first: int, t_last: int, topic: str) -> None:
        """Log times are >= 0 and non-decreasing per channel (the chunk's time range is kept by
        `PendingChunk.index`, from the messages it actually holds)."""
        if t_first < self._last_t[channel] or t_first < 0:
            raise RecorderError(
                f"{self.path}: {topic} message at t_ns={t_first} is negative or earlier than "
                f"the last one written (t_ns={self._last_t[channel]})"
            )
        self._last_t[channel] = t_last

    def _index_add(self, channel: int, t_ns: I64, offsets: NDArray[np.integer]) -> None:
        self._pending.index(channel, t_ns, offsets)
        self._count[channel] += int(t_ns.size)

    def _add_fixed(
        self, topic_name: str, layout: cdr.FixedLayout, values: Mapping[str, ArrayLike]
    ) -> None:
        """Append a block of one channel's fixed-layout messages (values["stamp"]: t_ns)."""
        t = np.asarray(values["stamp"], dtype=np.int64)
        if t.size == 0:
            return
        ch = self._channel[topic_name]
        self._check_time(ch, int(t[0]), int(t[-1]), topic_name)
        part = self._fixed_templates.get(topic_name)
        if part is None:
            part = self._fixed_templates[topic_name] = RecordTemplate(ch, layout, 0)
        rows = np.empty((t.size, len(part.template)), np.uint8)
        rows[:] = np.frombuffer(part.template, np.uint8)
        part.patch(rows, self._count[ch], t, values)
        self._index_add(ch, t, np.arange(t.size, dtype=np.int64) * rows.shape[1])
        self._pending.append(rows.reshape(-1).data)
        if self._pending.size >= CHUNK_TARGET_BYTES:
            self._cut_chunk()

    def _add_all(self, messages: Sequence[topics.Message]) -> None:
        """Append low-rate messages to the pending chunk (cut when it reaches the target); the
        index entries of the messages between two cuts are added per channel in one call."""
        self._file()
        for name in dict.fromkeys(m[0] for m in messages):
            if name not in self._registered:
                self._register(name)
        batch = _MessageBatch(self._pending.size)
        try:
            for topic_name, t_ns, payload in messages:
                ch = self._channel[topic_name]
                self._check_time(ch, t_ns, t_ns, topic_name)
                head = MESSAGE_HEAD.pack(
                    Opcode.MESSAGE, 22 + len(payload), ch, self._count[ch] & 0xFFFFFFFF, t_ns, t_ns
                )
                self._count[ch] += 1
                batch.add(ch, t_ns, head, payload)
                if batch.size >= CHUNK_TARGET_BYTES:
                    batch.commit(self._pending)
                    self._cut_chunk()
                    batch = _MessageBatch(self._pending.size)
        finally:
            batch.commit(self._pending)

    def _register(self, name: str) -> None:
        """Add the Channel of a `DEFERRED_TOPICS` topic before its first message: the pending
        chunk is cut, so the Channel record lies outside chunks like the others."""
        if name not in self._channel:
            raise RecorderError(f"{self.path}: {name!r} is not a session topic")
        t = topics.topic(name)
        schema_id = next(s.id for s in self._schemas if s.name == t.schema_name)
        channel = Channel(
            id=self._channel[name],
            topic=name,
            message_encoding=t.message_encoding,
            metadata={},
            schema_id=schema_id,
        )
        self._cut_chunk()
        self._emit(serialise(channel))
        self._channels = sorted([*self._channels, channel], key=lambda c: c.id)
        self._registered.add(name)

    def _cut_chunk(self) -> None:
        """Compress the pending messages into a Chunk, write it and its MessageIndex records."""
        if not self._pending:
            return
        self._out_file().chunk(self._pending)
        self._reset_pending()

    def _summary(self, position: int, chunk_indexes: Sequence[ChunkIndex]) -> bytes:
        """Summary section (at file offset ``position``), Footer and closing magic."""
        return summary_section(
            position,
            self._schemas,
            self._channels,
            self._count,
            chunk_indexes,
            self._att_indexes,
            self._meta_indexes,
        )


_ADVISE = getattr(os, "posix_fadvise", None)
_DONTNEED = getattr(os, "POSIX_FADV_DONTNEED", 0)


class _ChunkFile:
    """The file side of the writer: encodes (zstd, CRC) the chunks handed to it, writes them
    and the other records in order and hashes (sha256) everything written, so the file is
    never re-read for its checksum; `flushed` hands it all to the OS and reaches the stage
    ``mcap-chunk``. (A thread doing this beside the simulation was measured slower on two
    cores, the GIL going back and forth, and no faster on one.)"""

    def __init__(
        self, f: IO[bytes], compressor: zstandard.ZstdCompressor, path: Path, faults: Faults
    ) -> None:
        self._f, self._zstd, self._path, self._faults = f, compressor, path, faults
        self.position = 0
        self.chunk_indexes: list[ChunkIndex] = []
        self.sha = hashlib.sha256()
        self._synced = 0  # bytes handed to the OS' writeback so far

    def write(self, data: bytes) -> None:
        """Write serialised records after everything written before."""
        self._f.write(data)
        self.sha.update(data)
        self.position += len(data)

    def chunk(self, pending: PendingChunk) -> None:
        """Encode `pending` as a Chunk (+ MessageIndex records) and write it."""
        data, index = pending.encode(self._zstd, self.position)
        self.write(data)
        self.chunk_indexes.append(index)

    def flushed(self) -> None:
        """Everything written goes to the OS, then the stage is reached."""
        self._f.flush()
        # start the writeback of what was just written (not waited for; those pages are dirty,
        # so they stay cached): the fsync at close then has about one second's data left
        if _ADVISE is not None:  # POSIX_FADV_DONTNEED starts it on Linux; absent on macOS
            _ADVISE(self._f.fileno(), self._synced, self.position - self._synced, _DONTNEED)
            self._synced = self.position
        self._faults.reach(Stage.MCAP_CHUNK, self._path)


class _MessageBatch:
    """Message records for the pending chunk, whose size was ``base`` bytes, with their index
    entries grouped per channel (in message order)."""

    def __init__(self, base: int) -> None:
        self.base = self.size = base
        self.pieces: list[bytes | memoryview] = []
        self.entries: dict[int, tuple[list[int], list[int]]] = {}

    def add(self, channel: int, t_ns: int, head: bytes, payload: bytes | memoryview) -> None:
        times, offsets = self.entries.setdefault(channel, ([], []))
        times.append(t_ns)
        offsets.append(self.size - self.base)
        self.pieces += (head, payload)
        self.size += len(head) + memoryview(payload).nbytes

    def commit(self, pending: PendingChunk) -> None:
        """Index and append the batch (once)."""
        for channel, (times, offsets) in self.entries.items():
            pending.index(channel, np.array(times, np.int64), np.array(offsets, np.int64))
        if self.pieces:
            pending.append(*self.pieces)
        self.entries, self.pieces = {}, []


def _interleaved(
    rows: NDArray[np.uint8], tf_rows: NDArray[np.uint8], tf_idx: NDArray[np.intp]
) -> list[memoryview]:
    """Byte pieces of the records ``rows`` (n, w) with /tf record k spliced in after row
    tf_idx[k]. Evenly spaced /tf (every d-th row, the usual case) is one interleaved copy of
    the middle rows, so the pieces do not grow with the number of /tf samples."""
    n_tf = tf_idx.size
    if n_tf == 0:
        return [rows.reshape(-1).data]
    first, d = int(tf_idx[0]), int(tf_idx[1] - tf_idx[0]) if n_tf > 1 else 0
    if n_tf > 2 and d > 0 and bool((np.diff(tf_idx) == d).all()):
        end = first + 1 + (n_tf - 1) * d  # rows of the regular groups: first + 1 … end - 1
        groups = rows[first + 1 : end].reshape(n_tf - 1, d * rows.shape[1])
        middle = np.concatenate([groups, tf_rows[1:]], axis=1)
        return [
            rows[: first + 1].reshape(-1).data,
            tf_rows[0].data,
            middle.reshape(-1).data,
            rows[end:].reshape(-1).data,
        ]
    pieces: list[memoryview] = []
    prev = 0
    for k, i in enumerate(tf_idx.tolist()):
        pieces += (rows[prev : i + 1].reshape(-1).data, tf_rows[k].data)
        prev = i + 1
    pieces.append(rows[prev:].reshape(-1).data)
    return pieces
