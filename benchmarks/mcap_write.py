"""MCAP write throughput of one session: `SessionMcapWriter` vs. the best peer MCAP writer.

Writes ``--seconds`` (default 60) of synthetic 1 kHz StepBlocks (smooth joint motion + noise)
through `SessionMcapWriter`, one `write_steps` and one `flush()` per 1000 samples, /tf every
10th sample (rotations precomputed, as the session loop has them from its kinematics pass).
That file is read back (`read_recording`: its Schemas, Channels, Metadata, Attachment and the
messages of each Chunk) and the very same messages are written, chunk by chunk with one flush
per chunk, by

* the ``mcap`` Python writer (`mcap.writer.Writer`, ``compression=CompressionType.ZSTD``, the
  same ``chunk_size``, profile ros2, ``add_message(channel, log_time, data, publish_time,
  sequence)`` per message). It compresses each chunk with ``zstandard.compress(data)``, level 3
  fixed; for the same level as the others, the name ``zstandard`` in ``mcap.writer`` is pointed
  at a shim whose ``compress`` is ``zstandard.compress(data, level)`` for the duration of the
  write (`_mcap_zstd_level`, restored afterwards);
* the ``foxglove-sdk`` writer (`foxglove.open_mcap(path, context=own Context,
  writer_options=MCAPWriteOptions(compression=Zstd, compression_level=level,
  compression_threads=0, chunk_size=..., profile="ros2"))`). Its Python API has no "write this
  record" call: each of our channels becomes a raw ``foxglove.Channel(topic,
  message_encoding=..., schema=foxglove.Schema(name, encoding, data), context=...)`` and every
  message is ``channel.base.log(data, t)`` (the native call that ``channel.log(data,
  log_time=t)`` makes for bytes, minus its Python type dispatch; the SDK numbers ``sequence``
  itself and sets publish_time = log_time, as our messages have), metadata by
  ``write_metadata``, the config by ``attach``, one ``flush()`` per chunk. Its
  ``compression_level`` is an unsigned int (0 = zstd's default 3), so the common level is
  >= 1: the default ``--level 1`` is the fastest level all three can use;
  ``compression_threads=0`` makes its zstd single-threaded, as ours is;
* and, as the raw-copy reference, ``ndarray.tofile`` of the same message bytes (each chunk's
  payloads concatenated; no framing, no compression) + flush per chunk.

Every run is durable: open ... close incl. summary, then fsync (the foxglove file, closed by
the SDK, is fsynced through a new descriptor). Each writer's file is read back with the
``mcap`` reader and must hold the same (topic, log_time, data) sequence and message count, so
the comparison is fair. Rates are payload MB (10^6 bytes of message data) per second of wall
time, best of ``--repeats`` interleaved runs. ``SessionMcapWriter`` encodes the StepBlocks
inside its timed run; the peers get the encoded bytes for free.

Printed: MB/s of each, the ratios project / fastest peer at the common level (target >= 1.0)
and project at its own default level (what `phri record` writes) / tofile (target >= 0.25), and as
the LAST line both ratios with PASS/FAIL. Exits 0, or 1 where a file does not read back
with the same messages.

    python benchmarks/mcap_write.py [--seconds 60] [--repeats 5] [--level 1]
"""

from __future__ import annotations

import argparse
import contextlib
import os
import tempfile
import time
import types
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path

import foxglove
import mcap.writer
import numpy as np
import zstandard
from foxglove.mcap import MCAPCompression, MCAPWriteOptions
from mcap.reader import make_reader
from mcap.records import Attachment, Channel, Chunk, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader, breakup_chunk

from phri_data.recorders.mcap_chunks import CHUNK_TARGET_BYTES
from phri_data.recorders.mcap_writer import ZSTD_LEVEL, SessionMcapWriter
from phri_data.robot.description import JOINT_NAMES
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.records import StepBlock

TARGET_PEER = 1.0
TARGET_TOFILE = 0.25
COMMON_LEVEL = 1
"""zstd level of every writer: the lowest foxglove-sdk accepts (its level is unsigned)."""
BLOCK = 1000
TF_DECIMATION = 10


def synthetic_blocks(seconds: int, rng: np.random.Generator, n: int = BLOCK) -> list[StepBlock]:
    """``seconds`` blocks of ``n`` samples at 1 kHz (one block per second of sim time):
    sinusoidal joints (rad), their derivatives, noisy torques (N m) and wrench."""
    blocks = []
    for s in range(seconds):
        t_ns = (s * BLOCK + np.arange(n, dtype=np.int64)) * 1_000_000
        t = t_ns * 1e-9
        phase = np.arange(7) * 0.7
        q = 0.5 * np.sin(0.3 * t[:, None] + phase) + 1.0
        quat = np.zeros((n, 4))
        quat[:, 2], quat[:, 3] = np.sin(0.1 * t), np.cos(0.1 * t)
        blocks.append(
            StepBlock(
                t_ns=t_ns,
                q_rad=q,
                qd_rad_s=0.15 * np.cos(0.3 * t[:, None] + phase),
                tau_cmd_Nm=rng.normal(0.0, 2.0, (n, 7)),
                ee_pos_world_m=0.4 + 0.1 * np.sin(t[:, None] + np.arange(3)),
                ee_quat_world_xyzw=quat,
                wrench_ee_N=rng.normal(0.0, 1.0, (n, 6)),
                tau_human_Nm=rng.normal(0.0, 0.5, (n, 7)),
            )
        )
    return blocks


def tf_quats(blocks: list[StepBlock], kin: ArmKinematics) -> list[np.ndarray]:
    """Per block the (N_tf, 7, 4) xyzw joint rotations of its /tf samples."""
    dec = TF_DECIMATION * 1_000_000
    return [kin.joint_quaternions(b.q_rad[b.t_ns % dec == 0]) for b in blocks]


def write_project(
    path: Path, blocks: list[StepBlock], quats: list[np.ndarray], kin: ArmKinematics, level: int
) -> None:
    """`SessionMcapWriter`: open, write_steps + flush per block, close (summary + fsync)."""
    w = SessionMcapWriter(
        path,
        urdf=kin.urdf,
        joint_names=JOINT_NAMES,
        joint_origins=kin.joint_origins,
        metadata={"session_id": "bench"},
        config_json=b"{}",
        tf_decimation=TF_DECIMATION,
        compression_level=level,
    ).open()
    for b, qt in zip(blocks, quats, strict=True):
        w.write_steps(b, qt)
        w.flush()
    w.close()


@dataclass(frozen=True)
class Recording:
    """What a file holds, for a peer to write again: records of its data section, and the
    messages of each of its chunks in file order."""

    header: Header
    schemas: list[Schema]
    channels: list[Channel]
    metadata: list[Metadata]
    attachments: list[Attachment]
    chunks: list[list[Message]]

    @property
    def payload_bytes(self) -> int:
        return sum(len(m.data) for c in self.chunks for m in c)

    def messages(self) -> list[tuple[str, int, bytes]]:
        """(topic, log_time ns, data) of every message in file order."""
        topic = {c.id: c.topic for c in self.channels}
        return [(topic[m.channel_id], m.log_time, m.data) for c in self.chunks for m in c]


def read_recording(path: Path) -> Recording:
    """The records of ``path`` (a chunked MCAP), read with mcap's stream reader."""
    parts: dict[type, list] = {k: [] for k in (Header, Schema, Channel, Metadata, Attachment)}
    chunks: list[list[Message]] = []
    with path.open("rb") as f:
        for rec in StreamReader(f, emit_chunks=True).records:
            if isinstance(rec, Chunk):
                chunks.append([r for r in breakup_chunk(rec) if isinstance(r, Message)])
            elif type(rec) in parts and not (chunks and isinstance(rec, (Schema, Channel))):
                parts[type(rec)].append(rec)
    return Recording(
        parts[Header][0],
        parts[Schema],
        parts[Channel],
        parts[Metadata],
        parts[Attachment],
        chunks,
    )


@contextlib.contextmanager
def _mcap_zstd_level(level: int) -> Iterator[None]:
    """mcap.writer compresses with ``zstandard.compress(data)`` (level 3); use ``level``."""
    shim = types.SimpleNamespace(compress=lambda data: zstandard.compress(data, level))
    saved = mcap.writer.zstandard  # type: ignore[attr-defined]
    mcap.writer.zstandard = shim  # type: ignore[attr-defined]
    try:
        yield
    finally:
        mcap.writer.zstandard = saved  # type: ignore[attr-defined]


def write_mcap_py(path: Path, rec: Recording, level: int) -> None:
    """The same records through `mcap.writer.Writer` (zstd ``level``), flush per chunk, fsync."""
    with _mcap_zstd_level(level), path.open("xb") as f:
        w = mcap.writer.Writer(
            f, chunk_size=CHUNK_TARGET_BYTES, compression=mcap.writer.CompressionType.ZSTD
        )
        w.start(profile=rec.header.profile, library="mcap-python")
        schema_id = {s.id: w.register_schema(s.name, s.encoding, s.data) for s in rec.schemas}
        channel_id = {
            c.id: w.register_channel(c.topic, c.message_encoding, schema_id[c.schema_id])
            for c in rec.channels
        }
        for md in rec.metadata:
            w.add_metadata(md.name, md.metadata)
        for a in rec.attachments:
            w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        add = w.add_message
        for chunk in rec.chunks:
            for m in chunk:
                add(channel_id[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence)
            w.flush()
        w.finish()
        f.flush()
        os.fsync(f.fileno())


def write_foxglove(path: Path, rec: Recording, level: int) -> None:
    """The same messages through foxglove-sdk's MCAP writer (raw channels, zstd ``level``,
    single-threaded), flush per chunk; close, then fsync the file."""
    ctx = foxglove.Context()
    opts = MCAPWriteOptions(
        compression=MCAPCompression.Zstd,
        compression_level=level,
        compression_threads=0,
        chunk_size=CHUNK_TARGET_BYTES,
        profile=rec.header.profile,
    )
    w = foxglove.open_mcap(path, context=ctx, writer_options=opts)
    schemas = {
        s.id: foxglove.Schema(name=s.name, encoding=s.encoding, data=s.data) for s in rec.schemas
    }
    log: dict[int, Callable[..., None]] = {}
    for c in rec.channels:
        ch = foxglove.Channel(
            c.topic, message_encoding=c.message_encoding, schema=schemas[c.schema_id], context=ctx
        )
        log[c.id] = ch.base.log  # the raw call under Channel.log's type dispatch
    for md in rec.metadata:
        w.write_metadata(md.name, md.metadata)
    for a in rec.attachments:
        w.attach(
            log_time=a.log_time,
            create_time=a.create_time,
            name=a.name,
            media_type=a.media_type,
            data=a.data,
        )
    for chunk in rec.chunks:
        for m in chunk:
            log[m.channel_id](m.data, m.log_time)
        w.flush()
    w.close()
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_tofile(path: Path, arrays: list[np.ndarray]) -> None:
    """``ndarray.tofile`` + flush per chunk's payload bytes, then fsync."""
    with path.open("xb") as f:
        for a in arrays:
            a.tofile(f)
            f.flush()
        os.fsync(f.fileno())


def read_messages(path: Path) -> tuple[list[tuple[str, int, bytes]], int, int]:
    """((topic, log_time, data) in file order, the summary's message count, the compressed
    bytes of its chunks) via mcap's reader."""
    with path.open("rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        stats = summary.statistics if summary is not None else None
        if stats is None:
            raise ValueError(f"{path}: no summary statistics")
        msgs = [
            (c.topic, m.log_time, m.data) for _, c, m in reader.iter_messages(log_time_order=False)
        ]
    assert summary is not None
    return msgs, stats.message_count, sum(c.compressed_size for c in summary.chunk_indexes)


def timed(fn: Callable[[Path], None], path: Path) -> float:
    """Seconds of ``fn(path)``, a fresh file."""
    path.unlink(missing_ok=True)
    start = time.perf_counter()
    fn(path)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=int, default=60)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument(
        "--level", type=int, default=COMMON_LEVEL, help="zstd level of all three (>= 1)"
    )
    args = parser.parse_args()
    kin = ArmKinematics()
    blocks = synthetic_blocks(args.seconds, np.random.default_rng(0))
    quats = tf_quats(blocks, kin)
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory(dir=Path.cwd()) as tmp:
        d = Path(tmp)
        write_project(d / "ref.mcap", blocks, quats, kin, args.level)
        rec = read_recording(d / "ref.mcap")
        arrays = [np.frombuffer(b"".join(m.data for m in c), np.uint8) for c in rec.chunks]
        runs: dict[str, Callable[[Path], None]] = {
            "numpy.tofile": lambda p: write_tofile(p, arrays),
            "SessionMcapWriter": lambda p: write_project(p, blocks, quats, kin, args.level),
            "mcap (Python)": lambda p: write_mcap_py(p, rec, args.level),
            "foxglove-sdk": lambda p: write_foxglove(p, rec, args.level),
            f"SessionMcapWriter@{ZSTD_LEVEL}": lambda p: write_project(
                p, blocks, quats, kin, ZSTD_LEVEL
            ),
        }
        sizes: dict[str, int] = {}
        zstd: dict[str, int] = {}
        for r in range(args.repeats):  # interleaved, best of N for each
            for name, run in runs.items():
                path = d / f"run{r}.out"
                best[name] = min(best.get(name, float("inf")), timed(run, path))
                if r == 0:
                    sizes[name] = path.stat().st_size
                    if name != "numpy.tofile":
                        msgs, count, zstd[name] = read_messages(path)
                        if msgs != rec.messages() or count != len(msgs):
                            raise SystemExit(f"{name}: its file does not hold the same messages")
    ours = zstd["SessionMcapWriter"]
    for name in ("mcap (Python)", "foxglove-sdk"):  # level 1 vs 2: 0.3 % apart
        if abs(zstd[name] / ours - 1) > 0.002:
            raise SystemExit(
                f"{name}: {zstd[name]} B of zstd data vs ours {ours} B: not level {args.level}?"
            )
    mb = rec.payload_bytes / 1e6
    n_msgs = sum(map(len, rec.chunks))
    print(
        f"payload: {mb:.1f} MB of message data, {n_msgs} messages in {len(rec.chunks)} chunks"
        f" ({args.seconds} s of 1 kHz x 4 + /tf), zstd level {args.level},"
        f" chunk size {CHUNK_TARGET_BYTES} B"
    )
    print("durable (open ... close incl. summary + fsync), same messages, read back identical:")
    for name, t in best.items():
        z = f", zstd data {zstd[name] / 1e6:.2f} MB" if name in zstd else ""
        print(f"  {name:22s} {mb / t:8.1f} MB/s  file {sizes[name] / 1e6:6.1f} MB{z}")
    peers = ("mcap (Python)", "foxglove-sdk")
    fastest = min(peers, key=lambda n: best[n])
    r_peer = best[fastest] / best["SessionMcapWriter"]
    r_raw = best["numpy.tofile"] / best[f"SessionMcapWriter@{ZSTD_LEVEL}"]
    print(
        f"  project / fastest peer ({fastest}), zstd {args.level}: {r_peer:.3f}"
        f" (target >= {TARGET_PEER})"
    )
    print(
        f"  project at its own zstd {ZSTD_LEVEL} / numpy.tofile: {r_raw:.3f}"
        f" (target >= {TARGET_TOFILE})"
    )
    ok = r_peer >= TARGET_PEER and r_raw >= TARGET_TOFILE
    print(
        f"ratio vs fastest peer {r_peer:.3f} (>= {TARGET_PEER}, zstd {args.level}), vs tofile"
        f" {r_raw:.3f} (>= {TARGET_TOFILE}, zstd {ZSTD_LEVEL}): {'PASS' if ok else 'FAIL'}"
    )


if __name__ == "__main__":
    main()
