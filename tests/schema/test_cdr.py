"""CDR encoders: every payload decodes with mcap_ros2 to exactly the encoded values, and the
fixed-layout templates are byte-identical to the generic encoder and to mcap_ros2's own."""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from mcap.records import Schema
from mcap_ros2._dynamic import serialize_dynamic
from mcap_ros2.decoder import DecoderFactory

from phri_data.errors import SchemaError
from phri_data.schema import cdr, cdr_generic
from phri_data.schema.ros2_types import SCHEMA_NAMES, SCHEMAS, schema_text

NAMES = tuple(f"j2s7s300_joint_{i}" for i in range(1, 8))
T_MAX = (2**31 - 1) * 10**9 + 10**9 - 1  # last ns representable with int32 sec

times = st.integers(min_value=0, max_value=T_MAX)
frame_ids = st.text(st.characters(codec="utf-8", exclude_characters="\x00"), max_size=12)
floats = st.floats(allow_nan=False, width=64)


def f64(*shape: int) -> st.SearchStrategy[np.ndarray]:
    return hnp.arrays(np.float64, shape, elements=floats)


@cache
def _decoder(name: str) -> Any:
    sid = SCHEMA_NAMES.index(name) + 1
    schema = Schema(id=sid, name=name, encoding="ros2msg", data=SCHEMAS[name].encode())
    return DecoderFactory().decoder_for("cdr", schema)


def decode(name: str, payload: bytes | np.ndarray) -> Any:
    return _decoder(name)(bytes(payload))


@cache
def _reference(name: str) -> Any:
    return serialize_dynamic(name, SCHEMAS[name])[name]


def stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 10**9, "nanosec": t_ns % 10**9}


def assert_time(msg_time: Any, t_ns: int) -> None:
    assert (msg_time.sec, msg_time.nanosec) == (t_ns // 10**9, t_ns % 10**9)


def test_every_schema_parses_and_names_its_dependencies() -> None:
    for name in SCHEMA_NAMES:
        assert _decoder(name) is not None
    path = schema_text("nav_msgs/msg/Path")
    assert path.startswith("std_msgs/Header header\ngeometry_msgs/PoseStamped[] poses\n")
    sep = "\n" + "=" * 80 + "\nMSG: "
    assert path.count(sep) == 6  # Header, Time, PoseStamped, Pose, Point, Quaternion
    assert sep + "builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n" in path
    with pytest.raises(SchemaError, match="unknown ROS 2 message type"):
        schema_text("std_msgs/msg/Nope")


@settings(max_examples=60, deadline=None)
@given(t=st.lists(times, min_size=1, max_size=5), data=st.data())
def test_joint_state_template_matches_generic_and_reference(t: list[int], data: Any) -> None:
    n = len(t)
    q, qd, tau = (data.draw(f64(n, 7)) for _ in range(3))
    rows = cdr.joint_state_layout(NAMES).encode(
        {"stamp": np.array(t), "position": q, "velocity": qd, "effort": tau}
    )
    assert rows.shape == (n, cdr.joint_state_layout(NAMES).size)
    for i in range(n):
        payload = bytes(rows[i])
        assert payload[:4] == b"\x00\x01\x00\x00"
        assert payload == cdr_generic.encode_joint_state(t[i], NAMES, q[i], qd[i], tau[i])
        ref = _reference("sensor_msgs/msg/JointState")(
            {
                "header": {"stamp": stamp(t[i]), "frame_id": ""},
                "name": list(NAMES),
                "position": q[i].tolist(),
                "velocity": qd[i].tolist(),
                "effort": tau[i].tolist(),
            }
        )
        assert payload == ref
        msg = decode("sensor_msgs/msg/JointState", payload)
        assert_time(msg.header.stamp, t[i])
        assert msg.header.frame_id == "" and tuple(msg.name) == NAMES
        assert msg.position == q[i].tolist() and msg.velocity == qd[i].tolist()
        assert msg.effort == tau[i].tolist()


@settings(max_examples=60, deadline=None)
@given(
    names=st.lists(frame_ids, min_size=0, max_size=4),
    fields=st.sets(st.sampled_from(("position", "velocity", "effort"))),
    t=times,
    data=st.data(),
)
def test_joint_state_template_any_names_and_empty_arrays(
    names: list[str], fields: set[str], t: int, data: Any
) -> None:
    layout = cdr.joint_state_layout(names, fields=tuple(sorted(fields)))
    k = len(names)
    values = {f: data.draw(f64(1, k)) for f in fields}
    payload = bytes(layout.encode({"stamp": np.array([t]), **values})[0])
    order = ("position", "velocity", "effort")
    arrays = [values[f][0] if f in values else np.zeros(0) for f in order]
    assert payload == cdr_generic.encode_joint_state(t, names, *arrays)
    msg = decode("sensor_msgs/msg/JointState", payload)
    assert list(msg.name) == names
    for f, arr in zip(order, arrays, strict=True):
        assert getattr(msg, f) == arr.tolist()


@settings(max_examples=60, deadline=None)
@given(t=times, frame=frame_ids, pose=f64(7), wrench=f64(6))
def test_pose_and_wrench_templates(
    t: int, frame: str, pose: np.ndarray, wrench: np.ndarray
) -> None:
    values = {"stamp": np.array([t]), "position": pose[None, :3], "orientation": pose[None, 3:]}
    p = bytes(cdr.pose_stamped_layout(frame).encode(values)[0])
    assert p == cdr_generic.encode_pose_stamped(t, frame, pose[:3], pose[3:])
    msg = decode("geometry_msgs/msg/PoseStamped", p)
    assert_time(msg.header.stamp, t)
    assert msg.header.frame_id == frame
    got = [getattr(msg.pose.position, a) for a in "xyz"] + [
        getattr(msg.pose.orientation, a) for a in "xyzw"
    ]
    assert got == pose.tolist()
    w = bytes(
        cdr.wrench_stamped_layout(frame).encode({"stamp": np.array([t]), "wrench": wrench[None]})[0]
    )
    assert w == cdr_generic.encode_wrench_stamped(t, frame, wrench)
    ref = _reference("geometry_msgs/msg/WrenchStamped")(
        {
            "header": {"stamp": stamp(t), "frame_id": frame},
            "wrench": {
                "force": dict(zip("xyz", wrench[:3].tolist(), strict=True)),
                "torque": dict(zip("xyz", wrench[3:].tolist(), strict=True)),
            },
        }
    )
    assert w == ref
    msg = decode("geometry_msgs/msg/WrenchStamped", w)
    got = [getattr(v, a) for v in (msg.wrench.force, msg.wrench.torque) for a in "xyz"]
    assert got == wrench.tolist()


@settings(max_examples=40, deadline=None)
@given(
    frames=st.lists(st.tuples(frame_ids, frame_ids, f64(3)), min_size=1, max_size=8),
    t=st.lists(times, min_size=1, max_size=3),
    data=st.data(),
)
def test_tf_template_matches_generic(frames: list[Any], t: list[int], data: Any) -> None:
    layout = cdr.tf_message_layout([(p, c, xyz.tolist()) for p, c, xyz in frames])
    rot = data.draw(f64(len(t), len(frames), 4))
    rows = layout.encode({"stamp": np.array(t), "rotation": rot})
    for i, ti in enumerate(t):
        specs = [
            cdr_generic.TransformSpec(p, c, tuple(xyz.tolist()), tuple(rot[i, j].tolist()))
            for j, (p, c, xyz) in enumerate(frames)
        ]
        assert bytes(rows[i]) == cdr_generic.encode_tf_message(ti, specs)
        msg = decode("tf2_msgs/msg/TFMessage", rows[i])
        assert len(msg.transforms) == len(frames)
        for j, tf in enumerate(msg.transforms):
            assert_time(tf.header.stamp, ti)
            assert (tf.header.frame_id, tf.child_frame_id) == frames[j][:2]
            assert [
                tf.transform.translation.x,
                tf.transform.translation.y,
                tf.transform.translation.z,
            ] == frames[j][2].tolist()
            r = tf.transform.rotation
            assert [r.x, r.y, r.z, r.w] == rot[i, j].tolist()


@settings(max_examples=40, deadline=None)
@given(t=times, frame=frame_ids, p=f64(3), q=f64(4), cov=f64(6, 6), text=st.text(max_size=40))
def test_generic_point_pose_cov_string(
    t: int, frame: str, p: np.ndarray, q: np.ndarray, cov: np.ndarray, text: str
) -> None:
    msg = decode("geometry_msgs/msg/PointStamped", cdr_generic.encode_point_stamped(t, frame, p))
    assert_time(msg.header.stamp, t)
    assert msg.header.frame_id == frame and [msg.point.x, msg.point.y, msg.point.z] == p.tolist()
    payload = cdr_generic.encode_pose_with_covariance_stamped(t, frame, p, q, cov)
    msg = decode("geometry_msgs/msg/PoseWithCovarianceStamped", payload)
    pose = msg.pose.pose
    assert [pose.position.x, pose.position.y, pose.position.z] == p.tolist()
    assert [
        pose.orientation.x,
        pose.orientation.y,
        pose.orientation.z,
        pose.orientation.w,
    ] == q.tolist()
    assert list(msg.pose.covariance) == cov.ravel().tolist()
    assert decode("std_msgs/msg/String", cdr_generic.encode_string(text)).data == text
    assert cdr_generic.encode_string(text) == _reference("std_msgs/msg/String")({"data": text})


@settings(max_examples=40, deadline=None)
@given(t=times, w=st.integers(0, 6), data=st.data())
def test_generic_path_and_joint_trajectory(t: int, w: int, data: Any) -> None:
    stamps = data.draw(st.lists(times, min_size=w, max_size=w))
    xyz, joints = data.draw(f64(w, 3)), data.draw(f64(w, 7))
    msg = decode("nav_msgs/msg/Path", cdr_generic.encode_path(t, "world", stamps, xyz))
    assert_time(msg.header.stamp, t)
    assert len(msg.poses) == w
    for i, ps in enumerate(msg.poses):
        assert_time(ps.header.stamp, stamps[i])
        assert ps.header.frame_id == "world"
        assert [ps.pose.position.x, ps.pose.position.y, ps.pose.position.z] == xyz[i].tolist()
        o = ps.pose.orientation
        assert (o.x, o.y, o.z, o.w) == (0.0, 0.0, 0.0, 1.0)
    msg = decode(
        "trajectory_msgs/msg/JointTrajectory",
        cdr_generic.encode_joint_trajectory(t, NAMES, stamps, joints),
    )
    assert tuple(msg.joint_names) == NAMES and len(msg.points) == w
    for i, pt in enumerate(msg.points):
        assert pt.positions == joints[i].tolist()
        assert pt.velocities == pt.accelerations == pt.effort == []
        rel = stamps[i] - t  # may be negative: Duration(sec < 0, 0 <= nanosec < 1e9)
        assert pt.time_from_start.sec * 10**9 + pt.time_from_start.nanosec == rel


@settings(max_examples=40, deadline=None)
@given(values=hnp.arrays(np.float64, st.integers(0, 9), elements=floats), label=frame_ids)
def test_generic_float64_multiarray(values: np.ndarray, label: str) -> None:
    msg = decode(
        "std_msgs/msg/Float64MultiArray", cdr_generic.encode_float64_multiarray(values, label)
    )
    assert msg.data == values.tolist()
    (dim,) = msg.layout.dim
    assert (dim.label, dim.size, dim.stride, msg.layout.data_offset) == (
        label,
        values.size,
        values.size,
        0,
    )


def test_split_time_boundaries_and_range() -> None:
    sec, nsec = cdr.split_time(np.array([0, 1, 10**9 - 1, 10**9, -1, T_MAX]))
    assert sec.tolist() == [0, 0, 0, 1, -1, 2**31 - 1]
    assert nsec.tolist() == [0, 1, 10**9 - 1, 0, 10**9 - 1, 10**9 - 1]
    with pytest.raises(SchemaError, match="int32 sec"):
        cdr.split_time(np.array([T_MAX + 1]))


def test_template_rejects_bad_shapes_and_missing_fields() -> None:
    layout = cdr.pose_stamped_layout()
    t = np.array([0, 1])
    with pytest.raises(SchemaError, match=r"PoseStamped\.position: expected shape \(2, 3\)"):
        layout.encode({"stamp": t, "position": np.zeros((2, 4)), "orientation": np.zeros((2, 4))})
    with pytest.raises(SchemaError, match="no values for field 'orientation'"):
        layout.encode({"stamp": t, "position": np.zeros((2, 3))})
    with pytest.raises(SchemaError, match=r"PointStamped\.point"):
        cdr_generic.encode_point_stamped(0, "world", [1.0, 2.0])
    with pytest.raises(SchemaError, match="covariance"):
        cdr_generic.encode_pose_with_covariance_stamped(
            0, "world", [0, 0, 0], [0, 0, 0, 1], np.eye(3)
        )


@settings(max_examples=40, deadline=None)
@given(st.lists(times, min_size=0, max_size=6), st.data())
def test_template_decode_inverts_encode(t: list[int], data: Any) -> None:
    n = len(t)
    for layout in (
        cdr.wrench_stamped_layout("world"),
        cdr.pose_with_covariance_stamped_layout("world"),
        cdr.joint_state_layout(NAMES, fields=("effort",)),
    ):
        values: dict[str, Any] = {"stamp": np.array(t, dtype=np.int64)}
        for name, slot in layout.slots.items():
            if slot.kind == "f64":
                values[name] = data.draw(f64(n, slot.count))
        rows = layout.encode(values)
        decoded = layout.decode([bytes(r) for r in rows])
        assert decoded is not None
        for name, want in values.items():
            np.testing.assert_array_equal(decoded[name].reshape(np.shape(want)), want)


def test_template_decode_refuses_other_layouts() -> None:
    rows = cdr.wrench_stamped_layout("base").encode(
        {"stamp": np.zeros(2, np.int64), "wrench": np.ones((2, 6))}
    )
    world = cdr.wrench_stamped_layout("world")
    assert world.decode([bytes(r) for r in rows]) is None  # same size, other frame id
    assert world.decode([b"\x00\x01\x00\x00"]) is None  # other size
