"""Decode the viewer's topics of a session MCAP into arrays (`SessionStreams`).

The 1 kHz and hand-rate topics written by the project's recorder are fixed-size CDR messages:
they are decoded in one numpy pass with the writer's own templates
(`phri_data.schema.cdr.FixedLayout.decode`). The low-rate variable-size topics (paths, θ̂,
events, advice) are read with the session decoder's own readers (`phri_data.schema.cdr_read`),
one decoder per layout. Messages of any other layout (another writer, a different frame id, a
big-endian payload, another type) go through ``mcap_ros2``'s generic decoder, so a foreign but
well-typed file still views. The optional feedback topics (comparisons, demonstrations, e-stops)
are decoded into their records by `phri_data.viz.feedback_streams`.

Every time is int64 ns of the MCAP log time (sim time since the session start for recorded
sessions); positions are world frame (m), z up; covariances m².
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

import numpy as np
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from numpy.typing import NDArray

from phri_data.errors import DatasetError, ViewerError
from phri_data.robot.description import JOINT_NAMES
from phri_data.schema import cdr, cdr_read
from phri_data.schema.feedback import Feedback
from phri_data.schema.topics import WORLD_FRAME
from phri_data.store.mcapfile.scan import McapScan, scan_mcap
from phri_data.viz.feedback_streams import (
    FEEDBACK_VIEW_TOPICS,
    decode_feedback_topics,
    last_time_ns,
)

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

VIEW_TOPICS: Final = (
    "/ee_pose",
    "/human/wrench",
    "/human/joint_torque",
    "/human/hand_measured",
    "/human/hand_predicted",
    "/human/hand_horizon",
    "/plan",
    "/plan/deformed",
    "/learner/theta",
    "/events",
    "/human/advice",
    *FEEDBACK_VIEW_TOPICS,
)
"""Topics `phri view` decodes itself (the rest is left to Rerun's MCAP importer)."""

SESSION_METADATA: Final = "session"
"""Name of the MCAP Metadata record holding the session facts."""


@dataclass(frozen=True)
class TimedPaths:
    """Line strips over time: ``t_ns`` (K,), ``paths[k]`` (W_k, 3) world m."""

    t_ns: I64
    paths: list[F64]


@dataclass(frozen=True)
class SessionStreams:
    """What the viewer draws, decoded from one session MCAP (any field may be empty).

    ee_* (N,) ns / (N, 3) m; wrench_* (N,) ns / (N, 6) [F N, τ N·m] at the EE in world axes;
    tau_human_* (N,) ns / (N, 7) N·m; hand_measured_* (M,) / (M, 3); hand_predicted_* (M,),
    (M, 3), (M, 3, 3) m²; theta_* (K,) ns / (K, F); events: (t_ns, JSON object) in time order;
    feedback: the comparison, demonstration and e-stop records (`feedback_streams`), their times
    those of their own session, drawn ``feedback_offset_ns`` (ns) later.
    """

    facts: dict[str, str]
    ee_t_ns: I64
    ee_pos_world_m: F64
    wrench_t_ns: I64
    wrench_ee_N: F64
    tau_human_t_ns: I64
    tau_human_Nm: F64
    hand_measured_t_ns: I64
    hand_measured_world_m: F64
    hand_predicted_t_ns: I64
    hand_predicted_world_m: F64
    hand_cov_world_m2: F64
    hand_horizon: TimedPaths
    plans: dict[str, TimedPaths]
    theta_t_ns: I64
    theta: F64
    events: list[tuple[int, dict[str, Any]]] = field(default_factory=list)
    feedback: tuple[Feedback, ...] = ()
    feedback_offset_ns: int = 0

    @property
    def feature_names(self) -> list[str]:
        """The task's feature names from the session facts, or f0, f1, ... from θ̂'s width."""
        names = _json_list(self.facts.get("feature_names"))
        if names:
            return [str(n) for n in names]
        return [f"f{i}" for i in range(self.theta.shape[1] if self.theta.ndim == 2 else 0)]

    @property
    def theta_star(self) -> F64 | None:
        """θ* (F,) from the session facts, None when unknown."""
        values = _json_list(self.facts.get("theta_star"))
        return np.asarray(values, dtype=np.float64) if values else None

    def shifted(self, offset_ns: int) -> SessionStreams:
        """The same streams with ``offset_ns`` (int64 ns) added to every time (the event
        objects and feedback records keep their own times, within their session;
        ``feedback_offset_ns`` grows by ``offset_ns``)."""
        d = np.int64(offset_ns)

        def paths(p: TimedPaths) -> TimedPaths:
            return TimedPaths(p.t_ns + d, p.paths)

        return dataclasses.replace(
            self,
            ee_t_ns=self.ee_t_ns + d,
            wrench_t_ns=self.wrench_t_ns + d,
            tau_human_t_ns=self.tau_human_t_ns + d,
            hand_measured_t_ns=self.hand_measured_t_ns + d,
            hand_predicted_t_ns=self.hand_predicted_t_ns + d,
            hand_horizon=paths(self.hand_horizon),
            plans={kind: paths(p) for kind, p in self.plans.items()},
            theta_t_ns=self.theta_t_ns + d,
            events=[(t + offset_ns, event) for t, event in self.events],
            feedback_offset_ns=self.feedback_offset_ns + offset_ns,
        )

    @property
    def t_range_ns(self) -> tuple[int, int]:
        """(first, last) log time over the decoded streams and the feedback (a comparison
        asked after the task is answered after its last sample); (0, 0) when empty."""
        times = [t for t in (self.ee_t_ns, self.wrench_t_ns, self.theta_t_ns) if t.size]
        feedback_end = last_time_ns(self.feedback)
        if feedback_end is not None:
            times.append(np.array([feedback_end + self.feedback_offset_ns], dtype=np.int64))
        if not times:
            return (0, 0)
        return (min(int(t[0]) for t in times), max(int(t[-1]) for t in times))


@dataclass(frozen=True)
class ScannedStreams:
    """`read_streams` of one MCAP: its `SessionStreams` (None when no message of `VIEW_TOPICS`
    was readable), the messages read and the damaged chunks the scan skipped."""

    streams: SessionStreams | None
    messages: int
    damaged_chunks: int


def read_streams(path: Path) -> ScannedStreams:
    """Scan ``path`` for `VIEW_TOPICS` and decode them (`decode_streams`). Raises
    DatasetError for a file that is not an MCAP, ViewerError for a message that does not
    decode."""
    scan = scan_mcap(path, VIEW_TOPICS)
    n = scan.message_count()
    return ScannedStreams(decode_streams(scan) if n else None, n, scan.damaged_chunks)


def decode_streams(scan: McapScan) -> SessionStreams:
    """Decode the `VIEW_TOPICS` of ``scan`` (see module docstring)."""
    decoder = _GenericDecoder(scan)
    ee = _fixed(scan, decoder, "/ee_pose", cdr.pose_stamped_layout(WORLD_FRAME), _pose_fields)
    wrench = _fixed(
        scan, decoder, "/human/wrench", cdr.wrench_stamped_layout(WORLD_FRAME), _wrench_fields
    )
    tau_t, tau = _joint_efforts(scan, decoder, "/human/joint_torque")
    hand = _fixed(
        scan, decoder, "/human/hand_measured", cdr.point_stamped_layout(WORLD_FRAME), _point_fields
    )
    pred = _fixed(
        scan,
        decoder,
        "/human/hand_predicted",
        cdr.pose_with_covariance_stamped_layout(WORLD_FRAME),
        _pose_cov_fields,
    )
    theta_t, theta = _theta(scan, decoder)
    return SessionStreams(
        facts=dict(scan.metadata.get(SESSION_METADATA, {})),
        ee_t_ns=ee["stamp"],
        ee_pos_world_m=ee["position"].reshape(-1, 3),
        wrench_t_ns=wrench["stamp"],
        wrench_ee_N=wrench["wrench"].reshape(-1, 6),
        tau_human_t_ns=tau_t,
        tau_human_Nm=tau,
        hand_measured_t_ns=hand["stamp"],
        hand_measured_world_m=hand["point"].reshape(-1, 3),
        hand_predicted_t_ns=pred["stamp"],
        hand_predicted_world_m=pred["position"].reshape(-1, 3),
        hand_cov_world_m2=pred["covariance"].reshape(-1, 6, 6)[:, :3, :3].copy(),
        hand_horizon=_paths(scan, decoder, "/human/hand_horizon"),
        plans={kind: _paths(scan, decoder, topic) for kind, topic in _PLAN_TOPICS.items()},
        theta_t_ns=theta_t,
        theta=theta,
        events=_events(scan, decoder),
        feedback=decode_feedback_topics(scan),
    )


_PLAN_TOPICS: Final = {"planned": "/plan", "deformed": "/plan/deformed"}


class _GenericDecoder:
    """``mcap_ros2`` decoding of one topic's messages, by the channel's own schema."""

    def __init__(self, scan: McapScan) -> None:
        self.scan = scan
        self.factory = DecoderFactory()

    def decode(self, topic: str) -> list[tuple[int, Any]]:
        info = self.scan.schema_of(topic)
        messages = self.scan.messages.get(topic, [])
        if info is None or not messages:
            return []
        schema_id = next(c.schema_id for c in self.scan.channels.values() if c.topic == topic)
        schema = Schema(id=schema_id, name=info.name, encoding=info.encoding, data=info.data)
        decode = self.factory.decoder_for("cdr", schema)
        if decode is None:
            raise ViewerError(
                f"{self.scan.path}: topic {topic}: no ROS 2 decoder for schema {info.name!r}"
            )
        out = []
        for t_ns, payload in messages:
            try:
                out.append((t_ns, decode(payload)))
            except Exception as err:  # a malformed payload must not crash the viewer
                raise ViewerError(
                    f"{self.scan.path}: topic {topic}: message at log time {t_ns} ns does not "
                    f"decode as {info.name}: {err}"
                ) from err
        return out


Fields = Callable[[Any], dict[str, list[float] | int]]


def _fixed(
    scan: McapScan, decoder: _GenericDecoder, topic: str, layout: cdr.FixedLayout, fields: Fields
) -> dict[str, NDArray[Any]]:
    """Slot arrays of ``topic`` (empty arrays when absent): template fast path, else generic."""
    messages = scan.messages.get(topic, [])
    info = scan.schema_of(topic)
    if messages and info is not None and info.name == layout.schema_name:
        decoded = layout.decode([payload for _, payload in messages])
        if decoded is not None:
            decoded["stamp"] = np.fromiter((t for t, _ in messages), np.int64, len(messages))
            return decoded
    rows = [(t, fields(msg)) for t, msg in decoder.decode(topic)]
    out: dict[str, NDArray[Any]] = {"stamp": np.array([t for t, _ in rows], dtype=np.int64)}
    for name, slot in layout.slots.items():
        if slot.kind == "f64":
            values = [r[name] for _, r in rows]
            out[name] = np.asarray(values, dtype=np.float64).reshape(len(rows), slot.count)
    return out


def _xyz(v: Any) -> list[float]:
    return [float(v.x), float(v.y), float(v.z)]


def _pose_fields(msg: Any) -> dict[str, list[float] | int]:
    o = msg.pose.orientation
    return {"position": _xyz(msg.pose.position), "orientation": [o.x, o.y, o.z, o.w]}


def _wrench_fields(msg: Any) -> dict[str, list[float] | int]:
    return {"wrench": _xyz(msg.wrench.force) + _xyz(msg.wrench.torque)}


def _point_fields(msg: Any) -> dict[str, list[float] | int]:
    return {"point": _xyz(msg.point)}


def _pose_cov_fields(msg: Any) -> dict[str, list[float] | int]:
    pose = msg.pose.pose
    o = pose.orientation
    return {
        "position": _xyz(pose.position),
        "orientation": [o.x, o.y, o.z, o.w],
        "covariance": [float(c) for c in msg.pose.covariance],
    }


def _joint_efforts(scan: McapScan, decoder: _GenericDecoder, topic: str) -> tuple[I64, F64]:
    messages = scan.messages.get(topic, [])
    layout = cdr.joint_state_layout(JOINT_NAMES, fields=("effort",))
    decoded = layout.decode([payload for _, payload in messages]) if messages else None
    if decoded is not None:
        times = np.fromiter((t for t, _ in messages), np.int64, len(messages))
        efforts = np.asarray(decoded["effort"], dtype=np.float64)
        return times, efforts.reshape(len(messages), len(JOINT_NAMES))
    rows = decoder.decode(topic)
    return _times(rows), _ragged([msg.effort for _, msg in rows], len(JOINT_NAMES))


def _read(
    scan: McapScan, topic: str, schema_name: str, read: Callable[[bytes, str], Any]
) -> list[tuple[int, Any]] | None:
    """``topic``'s (log time, value) read by the project's reader of ``schema_name``; None when
    the channel has another type or a payload does not read (the generic decoder's turn)."""
    info = scan.schema_of(topic)
    messages = scan.messages.get(topic, [])
    if info is None or info.name != schema_name:
        return None
    try:
        return [(t, read(payload, f"{scan.path}: {topic}")) for t, payload in messages]
    except DatasetError:
        return None


def _paths(scan: McapScan, decoder: _GenericDecoder, topic: str) -> TimedPaths:
    rows = _read(scan, topic, "nav_msgs/msg/Path", lambda d, w: cdr_read.path_points(d, w)[1])
    if rows is None:
        rows = [
            (t, np.array([_xyz(p.pose.position) for p in msg.poses], dtype=np.float64))
            for t, msg in decoder.decode(topic)
        ]
    return TimedPaths(_times(rows), [np.asarray(p).reshape(-1, 3) for _, p in rows])


def _theta(scan: McapScan, decoder: _GenericDecoder) -> tuple[I64, F64]:
    topic = "/learner/theta"
    rows = _read(scan, topic, "std_msgs/msg/Float64MultiArray", cdr_read.float64_array)
    if rows is None:
        rows = [(t, msg.data) for t, msg in decoder.decode(topic)]
    return _times(rows), _ragged([data for _, data in rows], 0)


def _texts(scan: McapScan, decoder: _GenericDecoder, topic: str) -> list[tuple[int, str]]:
    """std_msgs/String messages of ``topic`` as (log time, text)."""
    rows = _read(scan, topic, "std_msgs/msg/String", cdr_read.string_data)
    if rows is None:
        rows = [(t, str(msg.data)) for t, msg in decoder.decode(topic)]
    return rows


def _times(rows: list[tuple[int, Any]]) -> I64:
    return np.array([t for t, _ in rows], dtype=np.int64)


def _ragged(values: list[Any], empty_width: int) -> F64:
    """(K, max length) float64 of K sequences, NaN-padded; (0, empty_width) when K = 0."""
    if not values:
        return np.zeros((0, empty_width))
    out = np.full((len(values), max(len(v) for v in values)), np.nan)
    for i, v in enumerate(values):
        out[i, : len(v)] = v
    return out


def _events(scan: McapScan, decoder: _GenericDecoder) -> list[tuple[int, dict[str, Any]]]:
    out = []
    for t_ns, text in _texts(scan, decoder, "/events"):
        try:
            event = json.loads(text)
        except json.JSONDecodeError:
            event = {"kind": "text", "text": text}
        out.append((t_ns, event if isinstance(event, dict) else {"kind": "text", "text": event}))
    for t_ns, text in _texts(scan, decoder, "/human/advice"):  # an option learner's advice
        try:
            advice = json.loads(text)
        except json.JSONDecodeError:
            advice = {"text": text}
        out.append((t_ns, {**(advice if isinstance(advice, dict) else {}), "kind": "advice"}))
    return sorted(out, key=lambda e: e[0])


def _json_list(text: str | None) -> list[Any]:
    if not text:
        return []
    try:
        value = json.loads(text)
    except json.JSONDecodeError:
        return []
    return value if isinstance(value, list) else []
