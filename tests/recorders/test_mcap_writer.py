"""SessionMcapWriter: round trip of every topic, MCAP structure, Rerun compatibility,
determinism and crash safety (SIGKILL after flush)."""

from __future__ import annotations

import io
import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import zlib
from collections import defaultdict
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zstandard
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, Message, MessageIndex, SummaryOffset
from mcap.stream_reader import StreamReader, breakup_chunk
from mcap_ros2.decoder import DecoderFactory
from twin_writer import twin_writer

from phri_data.errors import RecorderError, SchemaError
from phri_data.recorders.mcap_writer import CHUNK_TARGET_BYTES, LIBRARY, SessionMcapWriter
from phri_data.robot.description import JOINT_NAMES
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.records import EventRecord, HandBlock, PlanRecord, StepBlock, ThetaRecord
from phri_data.schema.topics import HORIZON_PERIOD_NS

RERUN = shutil.which("rerun")
RERUN_ENV = {**os.environ, "RERUN_ANALYTICS": "0"}
needs_rerun = pytest.mark.skipif(RERUN is None, reason="rerun CLI not installed")


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def step_block(t0_ms: int, n: int, rng: np.random.Generator) -> StepBlock:
    q = rng.uniform(-3, 3, (n, 7))
    quat = rng.normal(size=(n, 4))
    return StepBlock(
        t_ns=(t0_ms + np.arange(n, dtype=np.int64)) * 1_000_000,
        q_rad=q,
        qd_rad_s=rng.normal(size=(n, 7)),
        tau_cmd_Nm=rng.normal(size=(n, 7)),
        ee_pos_world_m=rng.normal(size=(n, 3)),
        ee_quat_world_xyzw=quat / np.linalg.norm(quat, axis=1, keepdims=True),
        wrench_ee_N=rng.normal(size=(n, 6)),
        tau_human_Nm=rng.normal(size=(n, 7)),
    )


def hand_block(t0_ms: int, k: int, rng: np.random.Generator) -> HandBlock:
    return HandBlock(
        t_ns=(t0_ms + 10 * np.arange(k, dtype=np.int64)) * 1_000_000,
        p_hand_true_world_m=rng.normal(size=(k, 3)),
        p_hand_measured_world_m=rng.normal(size=(k, 3)),
        p_hand_predicted_world_m=rng.normal(size=(k, 3)),
        cov_hand_world_m2=np.tile(np.diag([0.01, 0.02, 0.03]), (k, 1, 1)),
        horizon_world_m=rng.normal(size=(k, 5, 3)),
        horizon_dt_s=0.1,
    )


@dataclass
class Session:
    path: Path
    steps: list[StepBlock]
    hands: list[HandBlock]
    plans: list[PlanRecord]
    thetas: list[ThetaRecord]
    events: list[EventRecord]


def record(path: Path, kin: ArmKinematics, seconds: int = 3, seed: int = 0) -> Session:
    rng = np.random.default_rng(seed)
    s = Session(path, [], [], [], [], [])
    with twin_writer(
        path, kin, {"session_id": "s0", "seed": str(seed), "task": "cup"}, b'{"task": "cup"}'
    ) as w:
        for sec in range(seconds):
            t0 = 1000 * sec
            s.steps.append(step_block(t0, 1000, rng))
            w.write_steps(s.steps[-1])
            s.hands.append(hand_block(t0, 100, rng))
            w.write_hand(s.hands[-1])
            w_ = 31
            s.plans.append(
                PlanRecord(
                    t_ns=t0 * 1_000_000,
                    kind=("planned", "deformed")[sec % 2],
                    waypoints_rad=rng.normal(size=(w_, 7)),
                    waypoint_t_ns=t0 * 1_000_000 + np.arange(w_, dtype=np.int64) * 500_000_000,
                    ee_path_world_m=rng.normal(size=(w_, 3)),
                    theta=np.array([1.0, 0.1 * sec]),
                )
            )
            w.write_plan(s.plans[-1])
            s.thetas.append(ThetaRecord(t_ns=t0 * 1_000_000 + 5, theta=np.array([1.0, sec / 3])))
            w.write_theta(s.thetas[-1])
            s.events.append(
                EventRecord(
                    t_ns=t0 * 1_000_000 + 7,
                    kind="replan",
                    detail={"index": sec, "reason": "correction"},
                )
            )
            w.write_event(s.events[-1])
            w.flush()
    return s


@pytest.fixture(scope="module")
def session(tmp_path_factory: pytest.TempPathFactory, kin: ArmKinematics) -> Session:
    return record(tmp_path_factory.mktemp("mcap") / "s0.mcap", kin)


def decoded(path: Path) -> dict[str, list[tuple[int, Any]]]:
    out: dict[str, list[tuple[int, Any]]] = defaultdict(list)
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, msg, dec in reader.iter_decoded_messages(log_time_order=False):
            out[channel.topic].append((msg.log_time, dec))
    return out


def ns(stamp: Any) -> int:
    return int(stamp.sec) * 10**9 + int(stamp.nanosec)


def test_every_topic_round_trips(session: Session, kin: ArmKinematics) -> None:
    msgs = decoded(session.path)
    steps = {
        f: np.concatenate([getattr(b, f) for b in session.steps])
        for f in (
            "t_ns",
            "q_rad",
            "qd_rad_s",
            "tau_cmd_Nm",
            "ee_pos_world_m",
            "ee_quat_world_xyzw",
            "wrench_ee_N",
            "tau_human_Nm",
        )
    }
    t = steps["t_ns"]
    js = msgs["/joint_states"]
    assert [lt for lt, _ in js] == t.tolist()
    assert [ns(m.header.stamp) for _, m in js] == t.tolist()
    assert all(m.header.frame_id == "" and tuple(m.name) == JOINT_NAMES for _, m in js)
    assert np.array_equal([m.position for _, m in js], steps["q_rad"])
    assert np.array_equal([m.velocity for _, m in js], steps["qd_rad_s"])
    assert np.array_equal([m.effort for _, m in js], steps["tau_cmd_Nm"])
    human = msgs["/human/joint_torque"]
    assert np.array_equal([m.effort for _, m in human], steps["tau_human_Nm"])
    assert all(m.position == [] and m.velocity == [] for _, m in human)
    ee = msgs["/ee_pose"]
    assert all(m.header.frame_id == "world" for _, m in ee)
    assert np.array_equal(
        [[m.pose.position.x, m.pose.position.y, m.pose.position.z] for _, m in ee],
        steps["ee_pos_world_m"],
    )
    assert np.array_equal(
        [
            [m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z, m.pose.orientation.w]
            for _, m in ee
        ],
        steps["ee_quat_world_xyzw"],
    )
    wr = msgs["/human/wrench"]
    assert np.array_equal(
        [
            [
                m.wrench.force.x,
                m.wrench.force.y,
                m.wrench.force.z,
                m.wrench.torque.x,
                m.wrench.torque.y,
                m.wrench.torque.z,
            ]
            for _, m in wr
        ],
        steps["wrench_ee_N"],
    )
    # /tf: every 10th sample, one transform per movable joint, rotations from the kinematics
    tf = msgs["/tf"]
    tf_rows = np.flatnonzero(t % 10_000_000 == 0)
    assert [lt for lt, _ in tf] == t[tf_rows].tolist()
    expect = kin.joint_quaternions(steps["q_rad"][tf_rows])
    movable = [o for o in kin.joint_origins if o.movable]
    for k, (_, m) in enumerate(tf):
        assert len(m.transforms) == 7
        for j, tr in enumerate(m.transforms):
            assert ns(tr.header.stamp) == t[tf_rows[k]]
            assert (tr.header.frame_id, tr.child_frame_id) == (
                movable[j].parent_link,
                movable[j].child_link,
            )
            tl, r = tr.transform.translation, tr.transform.rotation
            assert (tl.x, tl.y, tl.z) == movable[j].xyz_m
            assert [r.x, r.y, r.z, r.w] == expect[k, j].tolist()
    # t = 0 messages
    ((t_urdf, urdf),) = msgs["/robot_description"]
    assert (t_urdf, urdf.data) == (0, kin.urdf)
    ((t_static, static),) = msgs["/tf_static"]
    fixed = [o for o in kin.joint_origins if not o.movable]
    assert t_static == 0
    assert [(x.header.frame_id, x.child_frame_id) for x in static.transforms] == [
        ("world", "j2s7s300_link_base"),
        *((o.parent_link, o.child_link) for o in fixed),
    ]
    # hand, plans, theta, events
    hand_t = np.concatenate([h.t_ns for h in session.hands])
    meas = np.concatenate([h.p_hand_measured_world_m for h in session.hands])
    got = msgs["/human/hand_measured"]
    assert [lt for lt, _ in got] == hand_t.tolist()
    assert np.array_equal([[m.point.x, m.point.y, m.point.z] for _, m in got], meas)
    assert len(msgs["/human/hand_predicted"]) == len(hand_t)
    horizon_t = [lt for lt, _ in msgs["/human/hand_horizon"]]
    assert horizon_t == [t for t in hand_t.tolist() if t % HORIZON_PERIOD_NS == 0]
    assert len(horizon_t) == 30  # 10 Hz over 3 s
    planned = [p for p in session.plans if p.kind == "planned"]
    deformed = [p for p in session.plans if p.kind == "deformed"]
    for topic_name, recs in (("/plan", planned), ("/plan/deformed", deformed)):
        got = msgs[topic_name]
        assert [lt for lt, _ in got] == [p.t_ns for p in recs]
        for (_, m), p in zip(got, recs, strict=True):
            assert [ns(x.header.stamp) for x in m.poses] == p.waypoint_t_ns.tolist()
            assert [
                [x.pose.position.x, x.pose.position.y, x.pose.position.z] for x in m.poses
            ] == p.ee_path_world_m.tolist()
        traj = msgs[topic_name + "/joint_trajectory"]
        assert [[pt.positions for pt in m.points] for _, m in traj] == [
            p.waypoints_rad.tolist() for p in recs
        ]
    assert [(lt, m.data) for lt, m in msgs["/learner/theta"]] == [
        (r.t_ns, r.theta.tolist()) for r in session.thetas
    ]
    events = [(lt, json.loads(m.data)) for lt, m in msgs["/events"]]
    assert events == [
        (e.t_ns, {"kind": e.kind, "t_ns": e.t_ns, **e.detail}) for e in session.events
    ]


def test_file_structure_summary_and_metadata(session: Session) -> None:
    check_message_indexes(session.path)
    with session.path.open("rb") as f:
        reader = make_reader(f)
        header = reader.get_header()
        summary = reader.get_summary()
        assert summary is not None and summary.statistics is not None
        (meta,) = list(reader.iter_metadata())
        (att,) = list(reader.iter_attachments())
    assert (header.profile, header.library) == ("ros2", LIBRARY)
    assert LIBRARY.startswith("phri-data ")
    assert meta.name == "session"
    assert meta.metadata == {"seed": "0", "session_id": "s0", "task": "cup"}
    assert (att.name, att.media_type, att.data) == (
        "config.json",
        "application/json",
        b'{"task": "cup"}',
    )
    stats = summary.statistics
    by_topic = {summary.channels[c].topic: n for c, n in stats.channel_message_counts.items()}
    assert by_topic["/joint_states"] == by_topic["/ee_pose"] == 3000
    assert by_topic["/human/wrench"] == by_topic["/human/joint_torque"] == 3000
    assert by_topic["/tf"] == 300 and by_topic["/human/hand_measured"] == 300
    assert by_topic["/robot_description"] == by_topic["/tf_static"] == 1
    assert stats.message_count == sum(by_topic.values())
    assert (stats.message_start_time, stats.message_end_time) == (0, 2_999_000_000)
    assert all(s.encoding == "ros2msg" for s in summary.schemas.values())
    assert all(c.message_encoding == "cdr" for c in summary.channels.values())
    assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
    assert stats.chunk_count == len(summary.chunk_indexes) >= 4  # t=0 chunk + one per flush
    # footer crc covers the summary section; chunk crcs are validated by the stream reader
    data = session.path.read_bytes()
    summary_start, offset_start, crc = struct.unpack_from("<QQI", data, len(data) - 8 - 20)
    assert data[summary_start - 13 : summary_start] == struct.pack("<BQI", 0x0F, 4, 0)  # DataEnd
    offsets = StreamReader(io.BytesIO(data[offset_start:]), skip_magic=True).records
    groups = [next(offsets) for _ in range(6)]  # then the Footer
    assert all(isinstance(g, SummaryOffset) for g in groups)
    assert [g.group_opcode for g in groups] == [0x03, 0x04, 0x0B, 0x08, 0x0A, 0x0D]
    for g in groups:  # each group holds only records of its opcode
        assert data[g.group_start] == g.group_opcode
    footer_head = struct.pack("<BQQQ", 0x02, 20, summary_start, offset_start)
    assert crc == zlib.crc32(footer_head, zlib.crc32(data[summary_start : len(data) - 8 - 29]))
    chunks = [
        r
        for r in StreamReader(io.BytesIO(data), validate_crcs=True, emit_chunks=True).records
        if isinstance(r, Chunk)
    ]
    assert len(chunks) == stats.chunk_count
    for c in chunks:
        assert c.uncompressed_crc == zlib.crc32(zstandard.decompress(c.data, c.uncompressed_size))


def check_message_indexes(path: Path) -> None:
    """Every MessageIndex entry points at a Message of its channel and log time in the
    preceding chunk; every ChunkIndex points at its chunk and message indexes."""
    data = path.read_bytes()
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    n_checked = 0
    for ci in summary.chunk_indexes:
        assert data[ci.chunk_start_offset] == 0x06
        chunk = next(
            StreamReader(
                io.BytesIO(data[ci.chunk_start_offset :][: ci.chunk_length]),
                skip_magic=True,
                emit_chunks=True,
            ).records
        )
        assert isinstance(chunk, Chunk)
        raw = zstandard.decompress(chunk.data, chunk.uncompressed_size)
        chunk_times = []
        for channel_id, offset in ci.message_index_offsets.items():
            assert data[offset] == 0x07  # MessageIndex
            index = next(StreamReader(io.BytesIO(data[offset:]), skip_magic=True).records)
            assert isinstance(index, MessageIndex) and index.channel_id == channel_id
            for log_time, rec_offset in index.records:
                opcode, _, ch, _, t = struct.unpack_from("<BQHIQ", raw, rec_offset)
                assert (opcode, ch, t) == (0x05, channel_id, log_time)
                chunk_times.append(t)
                n_checked += 1
        span = (min(chunk_times), max(chunk_times))  # exactly the chunk's messages (Foxglove)
        assert (ci.message_start_time, ci.message_end_time) == span, ci.chunk_start_offset
        assert (chunk.message_start_time, chunk.message_end_time) == span
    assert summary.statistics is not None and n_checked == summary.statistics.message_count


def test_order_indexes_and_chunk_sizes(tmp_path: Path, kin: ArmKinematics) -> None:
    path = tmp_path / "big.mcap"
    rng = np.random.default_rng(3)
    with twin_writer(path, kin) as w:
        w.write_steps(step_block(0, 6000, rng))  # one call, several chunks
        w.write_steps(step_block(6000, 5, rng))
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
        assert summary is not None
        f.seek(0)
        indexed = [
            (c.topic, m.log_time, m.data)
            for _, c, m in make_reader(f).iter_messages(log_time_order=False)
        ]
    sizes = [c.uncompressed_size for c in summary.chunk_indexes]
    assert len(sizes) >= 6 and max(sizes) <= CHUNK_TARGET_BYTES + 4096
    assert all(s >= CHUNK_TARGET_BYTES for s in sizes[1:-1])  # full chunks in between
    check_message_indexes(path)
    streamed = [
        (c.topic, m.log_time, m.data)
        for _, c, m in NonSeekingReader(path.open("rb")).iter_messages(log_time_order=False)
    ]
    assert streamed == indexed  # message indexes point at the same records, same order
    last: dict[str, int] = {}
    for topic_name, t, _ in streamed:
        assert t >= last.get(topic_name, 0)
        last[topic_name] = t
    hi_rate = [t for topic_name, t, _ in streamed if topic_name != "/robot_description"]
    assert hi_rate == sorted(hi_rate)  # the 1 kHz streams are interleaved in time order


def test_identical_input_gives_identical_bytes(tmp_path: Path, kin: ArmKinematics) -> None:
    a = record(tmp_path / "a.mcap", kin, seconds=2, seed=5)
    b = record(tmp_path / "b.mcap", kin, seconds=2, seed=5)
    assert a.path.read_bytes() == b.path.read_bytes()
    c = record(tmp_path / "c.mcap", kin, seconds=2, seed=6)
    assert c.path.read_bytes() != a.path.read_bytes()


def test_errors_name_file_field_and_value(tmp_path: Path, kin: ArmKinematics) -> None:
    path = tmp_path / "e.mcap"
    rng = np.random.default_rng(0)
    w = SessionMcapWriter(
        path,
        urdf=kin.urdf,
        joint_names=JOINT_NAMES,
        joint_origins=kin.joint_origins,
        metadata={},
        config_json=b"{}",
    )
    with pytest.raises(RecorderError, match="not open"):
        w.write_steps(step_block(0, 10, rng))
    w.open()
    with pytest.raises(RecorderError, match="needs tf_quat_xyzw or kinematics"):
        w.write_steps(step_block(0, 10, rng))
    with pytest.raises(SchemaError, match=r"tf_quat_xyzw must be \(10, 7, 4\) or \(1, 7, 4\)"):
        w.write_steps(step_block(0, 10, rng), np.zeros((3, 7, 4)))
    block = step_block(0, 10, rng)
    w.write_steps(block, kin.joint_quaternions(block.q_rad))
    with pytest.raises(RecorderError, match=r"e\.mcap: /joint_states message at t_ns=5000000"):
        w.write_steps(step_block(5, 10, rng), np.zeros((10, 7, 4)))
    bad = step_block(100, 10, rng)
    bad.q_rad[3, 4] = np.nan
    with pytest.raises(SchemaError, match=r"e\.mcap: StepBlock\.q_rad\[3, 4\] = nan"):
        w.write_steps(bad, np.zeros((10, 7, 4)))
    good = step_block(100, 10, rng)
    with pytest.raises(SchemaError, match=r"StepBlock\.wrench_ee_N must have shape \(10, 6\)"):
        w.write_steps(StepBlock(**{**good.__dict__, "wrench_ee_N": np.zeros((10, 3))}))
    with pytest.raises(SchemaError, match="kind must be one of"):
        w.write_event(EventRecord(t_ns=10**9, kind="boom"))
    w.close()
    w.close()  # idempotent
    with pytest.raises(RecorderError, match="closed"):
        w.flush()
    with pytest.raises(RecorderError, match="cannot create session file"):
        SessionMcapWriter(
            path,
            urdf="",
            joint_names=JOINT_NAMES,
            joint_origins=kin.joint_origins,
            metadata={},
            config_json=b"{}",
        ).open()
    assert len(decoded(path)["/joint_states"]) == 10  # the good block survived the bad calls
    args = {"urdf": "", "joint_names": JOINT_NAMES, "joint_origins": kin.joint_origins}
    with pytest.raises(RecorderError, match="metadata must map str to str"):
        SessionMcapWriter(tmp_path / "m.mcap", metadata={"seed": 1}, config_json=b"{}", **args)
    with pytest.raises(RecorderError, match="config_json is not JSON"):
        SessionMcapWriter(tmp_path / "m.mcap", metadata={}, config_json=b"{oops", **args)
    with pytest.raises(RecorderError, match="tf_decimation must be >= 1"):
        SessionMcapWriter(
            tmp_path / "m.mcap", metadata={}, config_json=b"{}", tf_decimation=0, **args
        )


@needs_rerun
def test_rerun_check_convert_verify_and_contents(session: Session, tmp_path: Path) -> None:
    def run(*args: str) -> subprocess.CompletedProcess[str]:
        assert RERUN is not None
        return subprocess.run(
            [RERUN, *args],
            capture_output=True,
            text=True,
            timeout=120,
            env=RERUN_ENV,
            stdin=subprocess.DEVNULL,
            check=False,
        )

    check = run("mcap", "check", str(session.path))
    assert check.returncode == 0, check.stdout + check.stderr
    assert "/joint_states" in check.stdout and "Issues" in check.stdout
    rrd = tmp_path / "s0.rrd"
    conv = run("mcap", "convert", str(session.path), "-o", str(rrd), "--application-id", "phri")
    assert conv.returncode == 0 and rrd.is_file(), conv.stderr
    assert "cannot be resolved" not in conv.stderr and "Failed" not in conv.stderr
    verify = run("rrd", "verify", str(rrd))
    assert verify.returncode == 0, verify.stderr
    printed = run("rrd", "print", str(rrd))
    assert printed.returncode == 0, printed.stderr
    out = printed.stdout
    for link in ("j2s7s300_link_base", "j2s7s300_link_1", "j2s7s300_link_7"):
        assert f"/j2s7s300/visual_geometries/{link}/visual_0" in out
    assert "Cylinders3D" in out and "Boxes3D" in out  # primitive URDF geometry
    tf_lines = [ln for ln in out.splitlines() if ln.rstrip().endswith("Transform3D:translation]")]
    assert any(" - /tf - " in ln for ln in tf_lines)
    assert any(" - /tf_static - " in ln for ln in tf_lines)
    assert " - /joint_states/position - data columns: [Scalars:scalars" in out
    assert " - /ee_pose - data columns: [CoordinateFrame:frame InstancePoses3D" in out


CHILD = r"""
import sys
import numpy as np
from phri_data.recorders.mcap_writer import SessionMcapWriter
from phri_data.robot.description import JOINT_NAMES
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.records import StepBlock
kin = ArmKinematics()
rng = np.random.default_rng(0)
w = SessionMcapWriter(sys.argv[1], urdf=kin.urdf, joint_names=JOINT_NAMES,
                      joint_origins=kin.joint_origins, metadata={}, config_json=b"{}",
                      kinematics=kin).open()
total = 2  # /robot_description + /tf_static
for s in range(100_000):
    x = rng.normal(size=(100, 7))
    w.write_steps(StepBlock(t_ns=(100 * s + np.arange(100)) * 1_000_000, q_rad=x, qd_rad_s=x,
                            tau_cmd_Nm=x, ee_pos_world_m=x[:, :3], ee_quat_world_xyzw=x[:, :4],
                            wrench_ee_N=x[:, :6], tau_human_Nm=x))
    total += 4 * 100 + 10
    if s % 3 == 2:
        w.flush()
        print(total, flush=True)
"""


def recover_messages(path: Path) -> list[tuple[str, int]]:
    """What a reader gets from a file without summary/footer, possibly torn mid-record."""
    out = []
    with path.open("rb") as f:
        try:
            for _, channel, msg in NonSeekingReader(f).iter_messages(log_time_order=False):
                out.append((channel.topic, msg.log_time))
        except (McapError, struct.error):
            pass  # the torn tail
    return out


def test_sigkill_after_flush_loses_nothing_flushed(tmp_path: Path) -> None:
    path = tmp_path / "crash.mcap"
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path)], stdout=subprocess.PIPE, text=True
    )
    assert proc.stdout is not None
    flushed = 0
    try:
        for _ in range(5):  # five flushes reported, the child keeps writing
            line = proc.stdout.readline()
            assert line, "child died before flushing"
            flushed = int(line)
    finally:
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    recovered = recover_messages(path)
    assert len(recovered) >= flushed > 0
    js = [t for topic_name, t in recovered if topic_name == "/joint_states"]
    assert js == list(range(0, len(js) * 1_000_000, 1_000_000))  # a gap-free prefix
    if RERUN is not None:
        rrd = tmp_path / "crash.rrd"
        conv = subprocess.run(
            [RERUN, "mcap", "convert", "--recover", str(path), "-o", str(rrd)],
            capture_output=True,
            text=True,
            timeout=120,
            env=RERUN_ENV,
            stdin=subprocess.DEVNULL,
            check=False,
        )
        assert conv.returncode == 0, conv.stderr
        verify = subprocess.run(
            [RERUN, "rrd", "verify", str(rrd)],
            capture_output=True,
            text=True,
            timeout=120,
            env=RERUN_ENV,
            check=False,
        )
        assert verify.returncode == 0, verify.stderr


def test_any_truncation_keeps_every_complete_chunk(session: Session, tmp_path: Path) -> None:
    data = session.path.read_bytes()
    with session.path.open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    chunks = [
        r for r in StreamReader(io.BytesIO(data), emit_chunks=True).records if isinstance(r, Chunk)
    ]
    per_chunk = [sum(isinstance(r, Message) for r in breakup_chunk(c)) for c in chunks]
    ends = [c.chunk_start_offset + c.chunk_length for c in summary.chunk_indexes]
    for cut in np.linspace(100, len(data) - 30, 25).astype(int):
        (tmp_path / "cut.mcap").write_bytes(data[:cut])
        complete = sum(n for n, end in zip(per_chunk, ends, strict=True) if end <= cut)
        assert len(recover_messages(tmp_path / "cut.mcap")) >= complete
    assert sum(per_chunk) == summary.statistics.message_count  # type: ignore[union-attr]
