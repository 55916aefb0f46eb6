"""Topic table, record -> message mapping and the Arrow schemas derived from the records."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
import pyarrow as pa
import pytest
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory

from phri_data.errors import SchemaError
from phri_data.schema import topics
from phri_data.schema.records import (
    CorrectionRecord,
    EventRecord,
    HandBlock,
    PlanRecord,
    StepBlock,
    ThetaRecord,
    check_arrays,
)
from phri_data.schema.ros2_types import SCHEMA_NAMES, SCHEMAS

NAMES = tuple(f"j2s7s300_joint_{i}" for i in range(1, 8))


@cache
def _decoder(name: str) -> Any:
    schema = Schema(SCHEMA_NAMES.index(name) + 1, SCHEMAS[name].encode(), "ros2msg", name)
    return DecoderFactory().decoder_for("cdr", schema)


def decode(topic: str, payload: bytes) -> Any:
    return _decoder(topics.topic(topic).schema_name)(payload)


def test_topic_table_matches_design() -> None:
    expected = {
        "/joint_states": "sensor_msgs/msg/JointState",
        "/tf": "tf2_msgs/msg/TFMessage",
        "/tf_static": "tf2_msgs/msg/TFMessage",
        "/robot_description": "std_msgs/msg/String",
        "/ee_pose": "geometry_msgs/msg/PoseStamped",
        "/human/wrench": "geometry_msgs/msg/WrenchStamped",
        "/human/joint_torque": "sensor_msgs/msg/JointState",
        "/human/hand_measured": "geometry_msgs/msg/PointStamped",
        "/human/hand_predicted": "geometry_msgs/msg/PoseWithCovarianceStamped",
        "/human/hand_horizon": "nav_msgs/msg/Path",
        "/plan": "nav_msgs/msg/Path",
        "/plan/deformed": "nav_msgs/msg/Path",
        "/plan/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
        "/plan/deformed/joint_trajectory": "trajectory_msgs/msg/JointTrajectory",
        "/learner/theta": "std_msgs/msg/Float64MultiArray",
        "/events": "std_msgs/msg/String",
        "/human/advice": "std_msgs/msg/String",
        "/human/comparison": "std_msgs/msg/String",
        "/human/demonstration": "std_msgs/msg/String",
        "/human/estop": "std_msgs/msg/String",
    }
    assert {t.name: t.schema_name for t in topics.TOPICS} == expected
    assert len(topics.TOPICS) == len(expected)  # no duplicates
    assert all(t.message_encoding == "cdr" and t.rate for t in topics.TOPICS)
    assert topics.topic("/joint_states").rate == "1 kHz"
    assert set(topics.schema_names()) == set(SCHEMA_NAMES)
    with pytest.raises(SchemaError, match=r"unknown topic '/nope'.*/joint_states"):
        topics.topic("/nope")


@dataclass(frozen=True)
class _Origin:
    name: str
    parent_link: str
    child_link: str
    xyz_m: tuple[float, float, float]
    quat_xyzw: tuple[float, float, float, float]
    movable: bool


def test_static_messages_keep_only_real_fixed_joints() -> None:
    origins = [
        _Origin("j1", "base", "l1", (0.0, 0.0, 0.1), (0.0, 0.0, 0.0, 1.0), True),
        _Origin("j7", "l1", "l7", (0.0, 0.0, 0.2), (0.0, 0.0, 0.0, 1.0), True),
        _Origin("f1", "l7", "finger", (0.1, 0.2, 0.3), (0.0, 1.0, 0.0, 0.0), False),
        _Origin("u", "universe", "base", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), False),
        _Origin("self", "l7", "l7", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 1.0), False),
    ]
    (t1, s1, p1), (t2, s2, p2) = topics.static_messages("<robot/>", origins)
    assert (t1, s1, decode(t1, p1).data) == ("/robot_description", 0, "<robot/>")
    assert (t2, s2) == ("/tf_static", 0)
    world, tf = decode(t2, p2).transforms  # world -> root, then the one real fixed joint
    assert (world.header.frame_id, world.child_frame_id) == ("world", "base")
    r = world.transform.rotation
    assert (world.transform.translation.z, r.x, r.y, r.z, r.w) == (0.0, 0.0, 0.0, 0.0, 1.0)
    assert (tf.header.frame_id, tf.child_frame_id) == ("l7", "finger")
    assert (tf.transform.translation.x, tf.transform.translation.z) == (0.1, 0.3)
    assert tf.transform.rotation.y == 1.0


def _hand(k: int = 25, h: int = 4) -> HandBlock:
    rng = np.random.default_rng(1)
    cov = np.array([np.diag(rng.uniform(0.1, 1.0, 3)) + 0.01 for _ in range(k)])
    return HandBlock(
        t_ns=np.arange(k, dtype=np.int64) * 10_000_000,  # 100 Hz
        p_hand_true_world_m=rng.normal(size=(k, 3)),
        p_hand_measured_world_m=rng.normal(size=(k, 3)),
        p_hand_predicted_world_m=rng.normal(size=(k, 3)),
        cov_hand_world_m2=cov,
        horizon_world_m=rng.normal(size=(k, h, 3)),
        horizon_dt_s=0.05,
    )


def test_hand_messages() -> None:
    block = _hand()
    msgs = topics.hand_messages(block)
    by_topic: dict[str, list[tuple[int, bytes]]] = {}
    for name, t, payload in msgs:
        by_topic.setdefault(name, []).append((t, payload))
    assert [t for t, _ in by_topic["/human/hand_measured"]] == block.t_ns.tolist()
    assert [t for t, _ in by_topic["/human/hand_predicted"]] == block.t_ns.tolist()
    horizon_t = [t for t in block.t_ns.tolist() if t % topics.HORIZON_PERIOD_NS == 0]
    assert [t for t, _ in by_topic["/human/hand_horizon"]] == horizon_t == [0, 10**8, 2 * 10**8]
    for stream in by_topic.values():  # time order per topic
        assert [t for t, _ in stream] == sorted(t for t, _ in stream)
    for k in range(len(block)):
        m = decode("/human/hand_measured", by_topic["/human/hand_measured"][k][1])
        assert m.header.frame_id == "world"
        assert [m.point.x, m.point.y, m.point.z] == block.p_hand_measured_world_m[k].tolist()
        p = decode("/human/hand_predicted", by_topic["/human/hand_predicted"][k][1])
        pos, rot = p.pose.pose.position, p.pose.pose.orientation
        assert [pos.x, pos.y, pos.z] == block.p_hand_predicted_world_m[k].tolist()
        assert (rot.x, rot.y, rot.z, rot.w) == (0.0, 0.0, 0.0, 1.0)
        cov = np.array(p.pose.covariance).reshape(6, 6)
        assert np.array_equal(cov[:3, :3], block.cov_hand_world_m2[k])
        assert not cov[3:].any() and not cov[:, 3:].any()
    for t, payload in by_topic["/human/hand_horizon"]:
        k = int(np.flatnonzero(block.t_ns == t)[0])
        path = decode("/human/hand_horizon", payload)
        assert len(path.poses) == block.horizon_world_m.shape[1]
        for h, ps in enumerate(path.poses):
            t_h = t + (h + 1) * 50_000_000
            assert ps.header.stamp.sec * 10**9 + ps.header.stamp.nanosec == t_h
            xyz = [ps.pose.position.x, ps.pose.position.y, ps.pose.position.z]
            assert xyz == block.horizon_world_m[k, h].tolist()


def _plan(kind: str = "planned", w: int = 5) -> PlanRecord:
    rng = np.random.default_rng(2)
    return PlanRecord(
        t_ns=2_000_000_000,
        kind=kind,
        waypoints_rad=rng.normal(size=(w, 7)),
        waypoint_t_ns=1_500_000_000 + np.arange(w, dtype=np.int64) * 500_000_000,
        ee_path_world_m=rng.normal(size=(w, 3)),
        theta=np.array([1.0, 0.5]),
    )


@pytest.mark.parametrize(
    ("kind", "path_topic", "traj_topic"),
    [
        ("planned", "/plan", "/plan/joint_trajectory"),
        ("deformed", "/plan/deformed", "/plan/deformed/joint_trajectory"),
    ],
)
def test_plan_messages(kind: str, path_topic: str, traj_topic: str) -> None:
    rec = _plan(kind)
    (t1, s1, path_payload), (t2, s2, traj_payload) = topics.plan_messages(rec, NAMES)
    assert (t1, t2, s1, s2) == (path_topic, traj_topic, rec.t_ns, rec.t_ns)
    path = decode(path_topic, path_payload)
    assert path.header.frame_id == "world"
    stamps = [p.header.stamp.sec * 10**9 + p.header.stamp.nanosec for p in path.poses]
    assert stamps == rec.waypoint_t_ns.tolist()
    assert [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses] == (
        rec.ee_path_world_m.tolist()
    )
    traj = decode(traj_topic, traj_payload)
    assert tuple(traj.joint_names) == NAMES
    assert [p.positions for p in traj.points] == rec.waypoints_rad.tolist()
    rel = [p.time_from_start.sec * 10**9 + p.time_from_start.nanosec for p in traj.points]
    assert rel == (rec.waypoint_t_ns - rec.t_ns).tolist()  # first one is -0.5 s
    with pytest.raises(SchemaError, match=r"PlanRecord\.kind must be one of"):
        topics.plan_messages(_plan("nope"), NAMES)


def test_theta_and_event_messages() -> None:
    name, t, payload = topics.theta_message(ThetaRecord(t_ns=7, theta=np.array([1.0, 2.5])))
    assert (name, t, decode(name, payload).data) == ("/learner/theta", 7, [1.0, 2.5])
    rec = EventRecord(t_ns=5, kind="correction_start", detail={"peak_N": 3.5, "index": 2})
    assert topics.event_json(rec) == ('{"index":2,"kind":"correction_start","peak_N":3.5,"t_ns":5}')
    name, t, payload = topics.event_message(rec)
    assert json.loads(decode(name, payload).data) == {
        "kind": "correction_start",
        "t_ns": 5,
        "peak_N": 3.5,
        "index": 2,
    }
    with pytest.raises(SchemaError, match=r"EventRecord\.kind must be one of"):
        topics.event_json(EventRecord(t_ns=0, kind="explode"))
    with pytest.raises(SchemaError, match="must not use the keys"):
        topics.event_json(EventRecord(t_ns=0, kind="replan", detail={"t_ns": 1}))
    with pytest.raises(SchemaError, match="not finite JSON"):
        topics.event_json(EventRecord(t_ns=0, kind="replan", detail={"x": float("nan")}))


def test_check_arrays_names_field_shape_and_bad_value() -> None:
    bad = _hand()
    check_arrays(bad)
    bad_shape = HandBlock(**{**bad.__dict__, "cov_hand_world_m2": np.zeros((3, 3))})
    with pytest.raises(SchemaError, match=r"HandBlock\.cov_hand_world_m2 must have shape"):
        check_arrays(bad_shape, "f.mcap")
    nan = bad.p_hand_measured_world_m.copy()
    nan[1, 2] = np.inf
    with pytest.raises(SchemaError, match=r"f\.mcap: HandBlock\.p_hand_measured_world_m\[1, 2\]"):
        check_arrays(HandBlock(**{**bad.__dict__, "p_hand_measured_world_m": nan}), "f.mcap")
    with pytest.raises(SchemaError, match="int64 ns"):
        check_arrays(HandBlock(**{**bad.__dict__, "t_ns": bad.t_ns.astype(float)}))
    with pytest.raises(SchemaError, match=r"waypoints_rad must have shape \(\*, 7\)"):
        check_arrays(PlanRecord(**{**_plan().__dict__, "waypoints_rad": np.zeros((5, 6))}))


def test_arrow_schema_from_records() -> None:
    steps = topics.arrow_schema(StepBlock, [("session_id", pa.string())])
    fsl = pa.list_
    assert steps.names == [
        "session_id",
        "t_ns",
        "q_rad",
        "qd_rad_s",
        "tau_cmd_Nm",
        "ee_pos_world_m",
        "ee_quat_world_xyzw",
        "wrench_ee_N",
        "tau_human_Nm",
    ]
    assert [f.type for f in steps] == [
        pa.string(),
        pa.int64(),
        fsl(pa.float64(), 7),
        fsl(pa.float64(), 7),
        fsl(pa.float64(), 7),
        fsl(pa.float64(), 3),
        fsl(pa.float64(), 4),
        fsl(pa.float64(), 6),
        fsl(pa.float64(), 7),
    ]
    assert steps.metadata is None
    plans = topics.arrow_schema(PlanRecord)
    assert plans.field("waypoints_rad").type == pa.list_(pa.list_(pa.float64(), 7))
    assert plans.field("waypoint_t_ns").type == pa.list_(pa.int64())
    assert plans.field("theta").type == pa.list_(pa.float64())
    assert plans.field("kind").type == pa.string()
    corr = topics.arrow_schema(CorrectionRecord)
    assert corr.field("effort_l2_Nm").type == pa.float64()
    assert corr.field("t_start_ns").type == pa.int64()
    hand = topics.arrow_schema(HandBlock)
    assert hand.field("cov_hand_world_m2").type == pa.list_(pa.list_(pa.float64(), 3), 3)
    assert topics.arrow_schema(EventRecord).field("detail").type == pa.string()


def test_arrow_schema_rejects_unknown_types_and_missing_shapes() -> None:
    @dataclass(frozen=True)
    class NoShape:
        x: np.ndarray = field(default_factory=lambda: np.zeros(1))

    @dataclass(frozen=True)
    class Weird:
        x: complex = 0j

    with pytest.raises(SchemaError, match=r"NoShape\.x: no Arrow type"):
        topics.arrow_schema(NoShape)
    with pytest.raises(SchemaError, match=r"Weird\.x: no Arrow type"):
        topics.arrow_schema(Weird)
    with pytest.raises(SchemaError, match="needs a record dataclass"):
        topics.arrow_schema(int)
