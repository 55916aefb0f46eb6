"""The session MCAP topic table (docs/format.md) and the Arrow schemas, both from the records.

`TOPICS` lists every channel of a session file in channel-id order: topic name, ROS 2 type,
message encoding ("cdr") and rate, plus which record fields feed it; the ``*_messages``
functions turn the low-rate records into ``(topic, log_time_ns, CDR payload)`` triples (the
1 kHz StepBlock streams use the template encoders in the MCAP writer). `arrow_schema` derives the
Parquet column types from the record dataclasses (their field types and ``shape`` metadata), so
the record types are the one schema source for both formats.
"""

from __future__ import annotations

import dataclasses
import json
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import TYPE_CHECKING, Any, Final, Protocol

import numpy as np

from phri_data.errors import SchemaError
from phri_data.schema import cdr, cdr_generic, records
from phri_data.schema.advice import AdviceRecord, advice_json
from phri_data.schema.feedback_codec import FEEDBACK_TOPICS
from phri_data.schema.records import EventRecord, HandBlock, PlanRecord, ThetaRecord
from phri_data.schema.ros2_types import SCHEMAS

if TYPE_CHECKING:
    import pyarrow as pa

WORLD_FRAME: Final = "world"
"""header.frame_id of world-frame data (the robot base frame, z up)."""


@dataclass(frozen=True)
class Topic:
    """One MCAP channel: ``name`` carries ``schema_name`` messages at ``rate``, from ``source``."""

    name: str
    schema_name: str
    rate: str
    source: str
    message_encoding: str = "cdr"


TOPICS: Final[tuple[Topic, ...]] = (
    Topic("/robot_description", "std_msgs/msg/String", "once at t=0", "the URDF text"),
    Topic(
        "/tf_static",
        "tf2_msgs/msg/TFMessage",
        "once at t=0",
        "world -> root link (identity), then the fixed URDF joints (movable=False): "
        "parent link -> child link",
    ),
    Topic(
        "/joint_states",
        "sensor_msgs/msg/JointState",
        "1 kHz",
        "StepBlock: position=q_rad, velocity=qd_rad_s, effort=tau_cmd_Nm; frame_id ''",
    ),
    Topic(
        "/ee_pose",
        "geometry_msgs/msg/PoseStamped",
        "1 kHz",
        "StepBlock: ee_pos_world_m, ee_quat_world_xyzw; frame 'world'",
    ),
    Topic(
        "/human/wrench",
        "geometry_msgs/msg/WrenchStamped",
        "1 kHz",
        "StepBlock.wrench_ee_N (applied at the EE, world axes); frame 'world'",
    ),
    Topic(
        "/human/joint_torque",
        "sensor_msgs/msg/JointState",
        "1 kHz",
        "StepBlock: effort=tau_human_Nm, position/velocity empty",
    ),
    Topic(
        "/tf",
        "tf2_msgs/msg/TFMessage",
        "every tf_decimation-th 1 kHz sample (100 Hz by default)",
        "one transform per movable joint: parent link -> child link, translation = joint "
        "origin, rotation = ArmKinematics.joint_quaternions(q_rad)",
    ),
    Topic(
        "/human/hand_measured",
        "geometry_msgs/msg/PointStamped",
        "hand rate",
        "HandBlock.p_hand_measured_world_m; frame 'world'",
    ),
    Topic(
        "/human/hand_predicted",
        "geometry_msgs/msg/PoseWithCovarianceStamped",
        "hand rate",
        "HandBlock: position=p_hand_predicted_world_m, orientation identity, covariance "
        "position block=cov_hand_world_m2 (rest 0); frame 'world'",
    ),
    Topic(
        "/human/hand_horizon",
        "nav_msgs/msg/Path",
        "hand rate",
        "HandBlock.horizon_world_m, pose h stamped t + (h+1)*horizon_dt_s; frame 'world'",
    ),
    Topic(
        "/plan",
        "nav_msgs/msg/Path",
        "on change",
        "PlanRecord(kind='planned').ee_path_world_m, poses stamped waypoint_t_ns",
    ),
    Topic(
        "/plan/joint_trajectory",
        "trajectory_msgs/msg/JointTrajectory",
        "on change",
        "PlanRecord(kind='planned').waypoints_rad, time_from_start = waypoint_t_ns - t_ns",
    ),
    Topic(
        "/plan/deformed",
        "nav_msgs/msg/Path",
        "on change",
        "PlanRecord(kind='deformed').ee_path_world_m, poses stamped waypoint_t_ns",
    ),
    Topic(
        "/plan/deformed/joint_trajectory",
        "trajectory_msgs/msg/JointTrajectory",
        "on change",
        "PlanRecord(kind='deformed').waypoints_rad, time_from_start = waypoint_t_ns - t_ns",
    ),
    Topic("/learner/theta", "std_msgs/msg/Float64MultiArray", "on change", "ThetaRecord.theta"),
    Topic(
        "/events",
        "std_msgs/msg/String",
        "on event",
        'EventRecord as compact JSON {"kind", "t_ns", **detail} with sorted keys',
    ),
    Topic(
        "/human/advice",
        "std_msgs/msg/String",
        "on advice",
        "AdviceRecord (an option learner's advice) as compact JSON with sorted keys",
    ),
    Topic(
        FEEDBACK_TOPICS["comparison"],
        "std_msgs/msg/String",
        "on answer",
        "ComparisonRecord as compact JSON with sorted keys (phri_data.schema.feedback_codec)",
    ),
    Topic(
        FEEDBACK_TOPICS["demonstration"],
        "std_msgs/msg/String",
        "on demonstration end",
        "DemonstrationRecord as compact JSON with sorted keys (phri_data.schema.feedback_codec)",
    ),
    Topic(
        FEEDBACK_TOPICS["estop"],
        "std_msgs/msg/String",
        "on e-stop",
        "EStopRecord as compact JSON with sorted keys (phri_data.schema.feedback_codec)",
    ),
)
"""Every channel of a session MCAP, in channel-id order (ids 1, 2, ...)."""

DEFERRED_TOPICS: Final = frozenset(FEEDBACK_TOPICS.values())
"""Topics whose Channel record the writer adds at their first message (2.1.0 feedback), so a
session without feedback has no such channel and the channels and layout of a 2.0.0 file."""

OPTIONAL_TOPICS: Final = frozenset({"/human/advice"}) | DEFERRED_TOPICS
"""Topics a session file may lack: the files of older formats have no channel for them
(/human/advice: 1.5.0), and the `DEFERRED_TOPICS` (2.1.0) exist only once used."""

TOPIC_BY_NAME: Final[Mapping[str, Topic]] = MappingProxyType({t.name: t for t in TOPICS})

PLAN_TOPICS: Final[Mapping[str, tuple[str, str]]] = MappingProxyType(
    {
        "planned": ("/plan", "/plan/joint_trajectory"),
        "deformed": ("/plan/deformed", "/plan/deformed/joint_trajectory"),
    }
)
"""PlanRecord.kind -> (EE path topic, joint trajectory topic)."""


def topic(name: str) -> Topic:
    """The `Topic` called ``name``; SchemaError listing the valid names otherwise."""
    try:
        return TOPIC_BY_NAME[name]
    except KeyError as err:
        raise SchemaError(f"unknown topic {name!r}; topics: {', '.join(TOPIC_BY_NAME)}") from err


def schema_names() -> tuple[str, ...]:
    """The ROS 2 types the topics use, each once, in order of first use (Schema ids 1, 2, ...)."""
    names = tuple(dict.fromkeys(t.schema_name for t in TOPICS))
    missing = [n for n in names if n not in SCHEMAS]
    if missing:
        raise SchemaError(f"topic table uses types without a schema text: {missing}")
    return names


# --------------------------------------------------------------------------- record -> messages


class JointOrigin(Protocol):
    """What the topics need of `phri_data.robot.kinematics.JointOrigin` (schema does not import
    robot): child pose in the parent link frame at q = 0."""

    @property
    def parent_link(self) -> str: ...
    @property
    def child_link(self) -> str: ...
    @property
    def xyz_m(self) -> tuple[float, float, float]: ...
    @property
    def quat_xyzw(self) -> tuple[float, float, float, float]: ...
    @property
    def movable(self) -> bool: ...


Message = tuple[str, int, bytes]
"""(topic, log_time ns, CDR payload) of one MCAP message."""


def static_messages(urdf: str, joint_origins: Sequence[JointOrigin]) -> list[Message]:
    """/robot_description and /tf_static at t=0.

    /tf_static holds, first, an identity ``world -> <root link>`` for every root of the joint
    tree (a parent link that is no joint's child, e.g. ``j2s7s300_link_base``): the world frame
    *is* the robot base frame, and this edge puts the world-frame topics (/ee_pose, the hand,
    the plans) into the robot's TF tree. Then every fixed joint (movable=False) whose parent and
    child differ and are not pinocchio's "universe".
    """
    joints = [
        o
        for o in joint_origins
        if o.parent_link != o.child_link and "universe" not in (o.parent_link, o.child_link)
    ]
    children = {o.child_link for o in joints}
    roots = dict.fromkeys(
        o.parent_link for o in joints if o.parent_link not in children | {WORLD_FRAME}
    )
    static = [
        cdr_generic.TransformSpec(WORLD_FRAME, r, (0.0, 0.0, 0.0), cdr_generic.IDENTITY_XYZW)
        for r in roots
    ]
    static += [
        cdr_generic.TransformSpec(o.parent_link, o.child_link, o.xyz_m, o.quat_xyzw)
        for o in joints
        if not o.movable
    ]
    return [
        ("/robot_description", 0, cdr_generic.encode_string(urdf)),
        ("/tf_static", 0, cdr_generic.encode_tf_message(0, static)),
    ]


_POINT_LAYOUT: Final = cdr.point_stamped_layout(WORLD_FRAME)
_POSE_COV_LAYOUT: Final = cdr.pose_with_covariance_stamped_layout(WORLD_FRAME)
HORIZON_PERIOD_NS: Final = 100_000_000
"""/human/hand_horizon is published every 100 ms of session time."""


def hand_fixed_streams(block: HandBlock) -> list[tuple[str, cdr.FixedLayout, dict[str, Any]]]:
    """The two 100 Hz hand streams as (topic, fixed layout, slot values) for block encoding:
    /human/hand_measured (PointStamped) and /human/hand_predicted (PoseWithCovarianceStamped:
    orientation identity, 6x6 covariance holding the 3x3 position block), world frame."""
    records.check_arrays(block)
    k = len(block)
    t = np.asarray(block.t_ns, dtype=np.int64)
    cov = np.zeros((k, 6, 6))
    cov[:, :3, :3] = block.cov_hand_world_m2
    return [
        (
            "/human/hand_measured",
            _POINT_LAYOUT,
            {"stamp": t, "point": block.p_hand_measured_world_m},
        ),
        (
            "/human/hand_predicted",
            _POSE_COV_LAYOUT,
            {
                "stamp": t,
                "position": block.p_hand_predicted_world_m,
                "orientation": np.tile(cdr_generic.IDENTITY_XYZW, (k, 1)),
                "covariance": cov.reshape(k, 36),
            },
        ),
    ]


def hand_horizon_messages(block: HandBlock) -> list[Message]:
    """/human/hand_horizon (pose h stamped t + (h+1) * horizon_dt_s) at the samples whose time
    is a multiple of HORIZON_PERIOD_NS (10 Hz): the horizon changes slowly, and a Path per
    100 Hz sample would dominate the recording cost."""
    horizon = np.asarray(block.horizon_world_m, dtype=np.float64)
    rows = np.flatnonzero(np.asarray(block.t_ns) % HORIZON_PERIOD_NS == 0)
    if rows.size == 0:
        return []
    t = np.asarray(block.t_ns, dtype=np.int64)[rows]
    steps = round(block.horizon_dt_s * 1e9) * np.arange(1, horizon.shape[1] + 1, dtype=np.int64)
    paths = cdr_generic.encode_paths(t, WORLD_FRAME, t[:, None] + steps[None, :], horizon[rows])
    return [("/human/hand_horizon", int(ti), data) for ti, data in zip(t, paths, strict=True)]


def hand_messages(block: HandBlock) -> list[Message]:
    """Every hand message of a block, one by one (`hand_fixed_streams` + the horizon)."""
    out: list[Message] = []
    for topic_name, layout, values in hand_fixed_streams(block):
        rows = layout.encode(values)
        out += [(topic_name, int(t), bytes(r)) for t, r in zip(values["stamp"], rows, strict=True)]
    return out + hand_horizon_messages(block)


def plan_messages(rec: PlanRecord, joint_names: Sequence[str]) -> list[Message]:
    """EE path (nav_msgs/Path, poses stamped per waypoint) and JointTrajectory of a plan."""
    if rec.kind not in PLAN_TOPICS:
        raise SchemaError(f"PlanRecord.kind must be one of {list(PLAN_TOPICS)}, got {rec.kind!r}")
    records.check_arrays(rec)
    path_topic, traj_topic = PLAN_TOPICS[rec.kind]
    return [
        (
            path_topic,
            rec.t_ns,
            cdr_generic.encode_path(rec.t_ns, WORLD_FRAME, rec.waypoint_t_ns, rec.ee_path_world_m),
        ),
        (
            traj_topic,
            rec.t_ns,
            cdr_generic.encode_joint_trajectory(
                rec.t_ns, joint_names, rec.waypoint_t_ns, rec.waypoints_rad
            ),
        ),
    ]


def theta_message(rec: ThetaRecord) -> Message:
    """/learner/theta: θ̂ (F,) as a Float64MultiArray with one dimension labelled "theta"."""
    records.check_arrays(rec)
    return "/learner/theta", rec.t_ns, cdr_generic.encode_float64_multiarray(rec.theta, "theta")


def event_json(rec: EventRecord) -> str:
    """Compact JSON ``{"kind", "t_ns", **detail}`` with sorted keys (the /events payload)."""
    if rec.kind not in records.EVENT_KINDS:
        raise SchemaError(
            f"EventRecord.kind must be one of {records.EVENT_KINDS}, got {rec.kind!r}"
        )
    clash = {"kind", "t_ns"} & set(rec.detail)
    if clash:
        raise SchemaError(f"EventRecord.detail must not use the keys {sorted(clash)}")
    try:
        return json.dumps(
            {"kind": rec.kind, "t_ns": rec.t_ns, **rec.detail},
            sort_keys=True,
            separators=(",", ":"),
            allow_nan=False,
        )
    except (TypeError, ValueError) as err:
        raise SchemaError(f"EventRecord.detail is not finite JSON: {rec.detail!r}") from err


def event_message(rec: EventRecord) -> Message:
    """/events: std_msgs/String carrying `event_json`."""
    return "/events", rec.t_ns, cdr_generic.encode_string(event_json(rec))


# --------------------------------------------------------------------------- Arrow schemas


def _arrow_type(cls: type, f: dataclasses.Field[Any], hint: object) -> pa.DataType:
    import pyarrow as pa

    scalars: dict[object, pa.DataType] = {
        int: pa.int64(),
        float: pa.float64(),
        str: pa.string(),
        bool: pa.bool_(),
    }
    if hint in scalars:
        return scalars[hint]
    if typing.get_origin(hint) is dict:
        return pa.string()  # JSON text (e.g. EventRecord.detail)
    arrays: dict[object, pa.DataType] = {records.F64: pa.float64(), records.I64: pa.int64()}
    if hint not in arrays:
        raise SchemaError(f"{cls.__name__}.{f.name}: no Arrow type for annotation {hint!r}")
    shape = f.metadata.get(records.SHAPE_KEY)
    if shape is None:
        raise SchemaError(f"{cls.__name__}.{f.name}: array field lacks 'shape' metadata")
    out = arrays[hint]
    for dim in reversed(shape):
        out = pa.list_(out) if dim is None else pa.list_(out, int(dim))
    return out


def arrow_schema(cls: type, prefix: Sequence[tuple[str, pa.DataType]] = ()) -> pa.Schema:
    """Arrow schema of one table row per sample (*Block records) or per record (the others).

    Types: int -> int64 (timestamps are int64 ns), float -> float64, str -> string,
    dict -> string (JSON); an array field of per-row shape () -> its scalar type, (k,) ->
    fixed_size_list<T>[k], (None,) -> list<T>, (None, k) -> list<fixed_size_list<T>[k]>,
    (a, b) -> fixed_size_list<fixed_size_list<T>[b]>[a]. ``prefix`` columns (e.g. session_id)
    come first. No schema-level metadata, so files stay byte-identical across runs.
    """
    import pyarrow as pa

    if not dataclasses.is_dataclass(cls):
        raise SchemaError(f"arrow_schema needs a record dataclass, got {cls!r}")
    hints = typing.get_type_hints(cls)
    columns = [pa.field(name, dtype, nullable=False) for name, dtype in prefix]
    for f in dataclasses.fields(cls):
        columns.append(pa.field(f.name, _arrow_type(cls, f, hints[f.name]), nullable=False))
    return pa.schema(columns)


def advice_message(rec: AdviceRecord) -> Message:
    """/human/advice: std_msgs/String carrying `advice_json`."""
    return "/human/advice", rec.t_ns, cdr_generic.encode_string(advice_json(rec))
