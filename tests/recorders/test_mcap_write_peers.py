"""SessionMcapWriter against the peer MCAP writers of ``benchmarks/mcap_write.py`` (same
messages read back from all three files), and a pin of the writer's bytes (chunk encoding must
not change when the writer is made faster)."""

from __future__ import annotations

import hashlib
import importlib.util
import struct
import sys
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest
from mcap.opcode import Opcode

from phri_data.recorders.mcap_writer import SessionMcapWriter
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.advice import AdviceRecord
from phri_data.schema.records import EventRecord, HandBlock, PlanRecord, StepBlock, ThetaRecord

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "mcap_write.py"


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    spec = importlib.util.spec_from_file_location("bench_mcap_write", BENCH)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up
    spec.loader.exec_module(module)
    return module


def test_the_three_writers_files_read_back_with_the_same_messages(
    bench: ModuleType, tmp_path: Path
) -> None:
    kin = ArmKinematics()
    blocks = bench.synthetic_blocks(2, np.random.default_rng(3), n=120)
    quats = bench.tf_quats(blocks, kin)
    ours = tmp_path / "ours.mcap"
    bench.write_project(ours, blocks, quats, kin, 1)
    rec = bench.read_recording(ours)
    expected = rec.messages()
    # 2 blocks x 120 samples x 4 streams + 2 x 12 /tf, + /robot_description and /tf_static
    assert len(expected) == 2 * 120 * 4 + 2 * 12 + 2
    assert len(rec.chunks) == 3  # t=0 statics, then one chunk per flushed block
    assert {m.sequence for m in rec.chunks[1]} >= set(range(120))
    for name, write in (("mcap", bench.write_mcap_py), ("foxglove", bench.write_foxglove)):
        path = tmp_path / f"{name}.mcap"
        write(path, rec, 1)
        msgs, count, _ = bench.read_messages(path)
        assert msgs == expected, name
        assert count == len(expected), name
        peer = bench.read_recording(path)
        assert [len(c) for c in peer.chunks] == [len(c) for c in rec.chunks], name
        assert {md.name: md.metadata for md in peer.metadata} == {
            "session": {"session_id": "bench"}
        }
        assert [(a.name, a.data) for a in peer.attachments] == [("config.json", b"{}")]
    msgs, count, _ = bench.read_messages(ours)
    assert msgs == expected and count == len(expected)


@dataclass(frozen=True)
class _Origin:
    parent_link: str
    child_link: str
    xyz_m: tuple[float, float, float]
    quat_xyzw: tuple[float, float, float, float]
    movable: bool


PINNED_SHA256 = "6183e28d998e6f5db317b8fb8943c21a8af0199d926286c0d1a681461e2fef37"
"""sha256 of `_pinned_records` for `_write_pinned`'s session (zstd output as of the pinned
zstandard in constraints.txt; re-pin only for an intended format change or a zstd upgrade)."""


def _write_pinned(path: Path) -> None:
    """A session using every writer call, from seeded inputs only (no kinematics, no URDF)."""
    rng = np.random.default_rng(11)
    links = [f"l{i}" for i in range(8)]
    origins = [
        _Origin(links[i], links[i + 1], (0.0, 0.0, 0.1 * i), (0, 0, 0, 1), True) for i in range(7)
    ]
    origins.append(_Origin("l7", "tool", (0.0, 0.0, 0.05), (0, 0, 0, 1), False))
    with SessionMcapWriter(
        path,
        urdf="<robot name='pinned'/>",
        joint_names=[f"j{i}" for i in range(7)],
        joint_origins=origins,
        metadata={"session_id": "pin", "seed": "11"},
        config_json=b'{"pin": true}',
    ) as w:
        t0 = 0
        for n in (2500, 700):  # the first block is cut at 1 MiB inside write_steps
            t = (t0 + np.arange(n, dtype=np.int64)) * 1_000_000
            quat = rng.normal(size=(n, 4))
            block = StepBlock(
                t_ns=t,
                q_rad=rng.uniform(-3, 3, (n, 7)),
                qd_rad_s=rng.normal(size=(n, 7)),
                tau_cmd_Nm=rng.normal(size=(n, 7)),
                ee_pos_world_m=rng.normal(size=(n, 3)),
                ee_quat_world_xyzw=quat / np.linalg.norm(quat, axis=1, keepdims=True),
                wrench_ee_N=rng.normal(size=(n, 6)),
                tau_human_Nm=rng.normal(size=(n, 7)),
            )
            w.write_steps(block, rng.normal(size=(n, 7, 4)))
            k = n // 10
            w.write_hand(
                HandBlock(
                    t_ns=t[::10],
                    p_hand_true_world_m=rng.normal(size=(k, 3)),
                    p_hand_measured_world_m=rng.normal(size=(k, 3)),
                    p_hand_predicted_world_m=rng.normal(size=(k, 3)),
                    cov_hand_world_m2=np.tile(np.eye(3) * 0.01, (k, 1, 1)),
                    horizon_world_m=rng.normal(size=(k, 4, 3)),
                    horizon_dt_s=0.1,
                )
            )
            w.write_plan(
                PlanRecord(
                    t_ns=int(t[0]),
                    kind="planned",
                    waypoints_rad=rng.normal(size=(9, 7)),
                    waypoint_t_ns=int(t[0]) + np.arange(9, dtype=np.int64) * 100_000_000,
                    ee_path_world_m=rng.normal(size=(9, 3)),
                    theta=np.array([1.0, 0.5]),
                )
            )
            w.write_theta(ThetaRecord(t_ns=int(t[1]), theta=rng.normal(size=3)))
            w.write_event(EventRecord(t_ns=int(t[2]), kind="replan", detail={"n": n}))
            w.write_advice(
                AdviceRecord(
                    t_ns=int(t[3]),
                    decision=t0 // 1000,
                    option="left",
                    correct=True,
                    requested_t_ns=int(t[2]),
                    arrived_t_ns=int(t[3]),
                    late=False,
                    taken=True,
                    chosen="left",
                )
            )
            w.flush()
            t0 += n


def _pinned_records(data: bytes) -> tuple[bytes, set[int]]:
    """Every record but those holding file offsets or the library name (Header, Footer,
    ChunkIndex, AttachmentIndex, MetadataIndex, SummaryOffset), concatenated; their opcodes."""
    skip = {
        Opcode.HEADER,
        Opcode.FOOTER,
        Opcode.CHUNK_INDEX,
        Opcode.ATTACHMENT_INDEX,
        Opcode.METADATA_INDEX,
        Opcode.SUMMARY_OFFSET,
    }
    pos, kept, seen = 8, [], set()
    while pos < len(data) - 8:
        op, length = struct.unpack_from("<BQ", data, pos)
        seen.add(op)
        if op not in skip:
            kept.append(data[pos : pos + 9 + length])
        pos += 9 + length
    assert pos == len(data) - 8
    return b"".join(kept), seen


def test_the_writers_bytes_are_pinned(tmp_path: Path) -> None:
    _write_pinned(tmp_path / "pin.mcap")
    kept, seen = _pinned_records((tmp_path / "pin.mcap").read_bytes())
    assert {Opcode.CHUNK, Opcode.MESSAGE_INDEX, Opcode.STATISTICS} <= seen
    assert hashlib.sha256(kept).hexdigest() == PINNED_SHA256
