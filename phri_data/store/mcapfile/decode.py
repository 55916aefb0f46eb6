"""Decode a session MCAP back into the record types (the inverse of the session writer).

`decode_session` reads a complete session file (docs/format.md) with `scan.scan_mcap` (the one
record walk, on its fast path) and returns its `StepBlock` (1 kHz streams), `PlanRecord`s,
`ThetaRecord`s, `EventRecord`s, feedback records (2.1.0), the ``session`` Metadata and the
``config.json`` attachment, from which `phri dataset repair` regenerates the Parquet tables.
The four 1 kHz streams are decoded with the writer's own fixed layouts
(`phri_data.schema.cdr`): every payload must match the layout's template byte for byte outside
the number slots, so the decoded float64 values are exactly the ones written. Low-rate messages
(Path, JointTrajectory, Float64MultiArray, String) go through `phri_data.schema.cdr_read` (the
viewer's decoder of the same layouts), the feedback topics through
`phri_data.schema.feedback_codec`. Any mismatch raises `DatasetError` naming the file, topic and
message.

Time: ``t_ns`` is int64 ns of session time (Time stamps: sec * 1e9 + nanosec). A plan's θ is the
last /learner/theta message at or before the plan's time (the recorder publishes θ right after
the plan it was planned with, at the same time).
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np

from phri_data.errors import DatasetError
from phri_data.schema import cdr
from phri_data.schema.cdr_read import (
    CdrReader,
    float64_array,
    path_points,
    string_data,
    trajectory_points,
)
from phri_data.schema.feedback import Feedback, feedback_order, feedback_time_ns
from phri_data.schema.feedback_codec import FEEDBACK_TOPICS, decode_feedback
from phri_data.schema.records import (
    EVENT_KINDS,
    EventRecord,
    PlanRecord,
    StepBlock,
    ThetaRecord,
)
from phri_data.schema.topics import PLAN_TOPICS
from phri_data.store.mcapfile.scan import scan_mcap

Message = tuple[int, bytes]
"""One message of a topic: (log time ns, CDR payload)."""
_TOPICS: Final = (
    "/joint_states",
    "/ee_pose",
    "/human/wrench",
    "/human/joint_torque",
    "/learner/theta",
    "/events",
    *(topic for pair in PLAN_TOPICS.values() for topic in pair),
    *FEEDBACK_TOPICS.values(),
)
"""The topics a session is decoded from (the others are not kept by the scan)."""


@dataclass(frozen=True)
class DecodedSession:
    """One session MCAP as records; ``complete``: it ends with a ``session_end`` event."""

    path: Path
    metadata: dict[str, str]
    config: dict[str, Any]
    steps: StepBlock
    plans: tuple[PlanRecord, ...]
    thetas: tuple[ThetaRecord, ...]
    events: tuple[EventRecord, ...]
    feedback: tuple[Feedback, ...] = ()
    """Comparisons, demonstrations and e-stops (format 2.1.0), in log-time order (at one time:
    the `FEEDBACK_TOPICS` order)."""

    @property
    def session_id(self) -> str:
        return self.metadata.get("session_id", "")

    @property
    def complete(self) -> bool:
        return any(e.kind == "session_end" for e in self.events)


def decode_session(path: str | os.PathLike[str]) -> DecodedSession:
    """Decode the session MCAP at ``path`` (must be intact: no truncation, no bad chunk)."""
    p = Path(path)
    scan = scan_mcap(p, _TOPICS)
    if scan.problems or scan.damaged_chunks or not scan.complete:
        problem = (scan.problems or [scan.stop_reason or "a damaged chunk"])[0]
        raise DatasetError(f"{p}: cannot decode a damaged MCAP ({problem})")
    by_topic = scan.messages
    metadata = dict(scan.metadata.get("session", {}))
    if not metadata:
        raise DatasetError(f"{p}: no 'session' Metadata record")
    configs = [a for a in scan.attachments if a.name == "config.json"]
    if not configs:
        raise DatasetError(f"{p}: no config.json attachment")
    config = _json_object(configs[-1].data, f"{p}: attachment config.json")
    thetas = tuple(_theta(m, f"{p}: /learner/theta") for m in by_topic.get("/learner/theta", []))
    return DecodedSession(
        path=p,
        metadata=metadata,
        config=config,
        steps=_steps(by_topic, str(p)),
        plans=_plans(by_topic, thetas, str(p)),
        thetas=thetas,
        events=tuple(_event(m, f"{p}: /events") for m in by_topic.get("/events", [])),
        feedback=decode_feedback_messages(by_topic, str(p)),
    )


# --------------------------------------------------------------------------- 1 kHz streams


def _steps(by_topic: dict[str, list[Message]], where: str) -> StepBlock:
    joints = by_topic.get("/joint_states", [])
    if not joints:
        raise DatasetError(f"{where}: no /joint_states messages")
    head = CdrReader(joints[0][1], f"{where}: /joint_states")
    head.time_ns()
    frame = head.string()
    names = [head.string() for _ in range(head.count(5))]
    pose_frame = _frame(by_topic, "/ee_pose", where)
    wrench_frame = _frame(by_topic, "/human/wrench", where)
    streams = {
        "/joint_states": cdr.joint_state_layout(names, frame_id=frame),
        "/ee_pose": cdr.pose_stamped_layout(pose_frame),
        "/human/wrench": cdr.wrench_stamped_layout(wrench_frame),
        "/human/joint_torque": cdr.joint_state_layout(names, fields=("effort",), frame_id=frame),
    }
    values = {
        topic: decode_fixed(layout, [m[1] for m in by_topic.get(topic, [])], f"{where}: {topic}")
        for topic, layout in streams.items()
    }
    t_ns = values["/joint_states"]["stamp"]
    for topic, v in values.items():
        if v["stamp"].shape != t_ns.shape or not np.array_equal(v["stamp"], t_ns):
            raise DatasetError(f"{where}: {topic} stamps differ from /joint_states")
    js, pose = values["/joint_states"], values["/ee_pose"]
    try:
        return StepBlock(
            t_ns=t_ns,
            q_rad=js["position"],
            qd_rad_s=js["velocity"],
            tau_cmd_Nm=js["effort"],
            ee_pos_world_m=pose["position"],
            ee_quat_world_xyzw=pose["orientation"],
            wrench_ee_N=values["/human/wrench"]["wrench"],
            tau_human_Nm=values["/human/joint_torque"]["effort"],
        )
    except TypeError as err:
        raise DatasetError(f"{where}: 1 kHz streams do not form a StepBlock: {err}") from err


def _frame(by_topic: dict[str, list[Message]], topic: str, where: str) -> str:
    messages = by_topic.get(topic, [])
    if not messages:
        raise DatasetError(f"{where}: no {topic} messages")
    reader = CdrReader(messages[0][1], f"{where}: {topic}")
    reader.time_ns()
    return reader.string()


def decode_fixed(
    layout: cdr.FixedLayout, payloads: Sequence[bytes], where: str
) -> dict[str, np.ndarray]:
    """`cdr.FixedLayout.decode` of N payloads ("stamp" (N,) int64 ns, f64 slots (N, count) or
    (N, len(offsets), count) when grouped), or DatasetError naming the first message that is
    not of the layout (another size, names, frames or differing stamps)."""
    decoded = layout.decode(payloads)
    if decoded is None:
        bad = next(i for i, p in enumerate(payloads) if layout.decode([p]) is None)
        raise DatasetError(
            f"{where}: message {bad} ({len(payloads[bad])} bytes) is not a "
            f"{layout.schema_name} of the recorder's layout ({layout.size} bytes)"
        )
    return decoded


# --------------------------------------------------------------------------- low-rate topics


def _plans(
    by_topic: dict[str, list[Message]], thetas: Sequence[ThetaRecord], where: str
) -> tuple[PlanRecord, ...]:
    found: list[tuple[int, PlanRecord]] = []
    theta_t = np.array([th.t_ns for th in thetas], dtype=np.int64)
    for kind, (path_topic, traj_topic) in PLAN_TOPICS.items():
        paths, trajs = by_topic.get(path_topic, []), by_topic.get(traj_topic, [])
        if len(paths) != len(trajs):
            raise DatasetError(f"{where}: {len(paths)} {path_topic} but {len(trajs)} {traj_topic}")
        for path_msg, traj_msg in zip(paths, trajs, strict=True):
            t = int(path_msg[0])
            stamps, xyz = path_points(path_msg[1], f"{where}: {path_topic}")
            offsets, waypoints = trajectory_points(traj_msg[1], f"{where}: {traj_topic}")
            if traj_msg[0] != t or not np.array_equal(offsets + t, stamps):
                raise DatasetError(f"{where}: {traj_topic} at t_ns={t} does not match {path_topic}")
            k = int(np.searchsorted(theta_t, t, side="right")) - 1
            theta = thetas[k].theta if k >= 0 else np.zeros(0)
            rec = PlanRecord(t, kind, waypoints, stamps, xyz, np.array(theta, dtype=np.float64))
            found.append((0 if kind == "deformed" else 1, rec))
    # the recorder writes, at one time, the deformation before the plan made from it
    found.sort(key=lambda item: (item[1].t_ns, item[0]))
    return tuple(rec for _, rec in found)


def decode_feedback_messages(
    by_topic: Mapping[str, Sequence[Message]], where: str
) -> tuple[Feedback, ...]:
    """The feedback records of a session's messages (topic -> (log_time_ns, payload)), in
    `feedback_order`; DatasetError naming `where`, the log time and the topic for a message
    that does not decode or whose log time is not its record's `feedback_time_ns`."""
    found: list[Feedback] = []
    for topic in FEEDBACK_TOPICS.values():
        for t_msg, payload in by_topic.get(topic, []):
            try:
                rec = decode_feedback(topic, payload)
            except DatasetError as err:
                text = str(err) if str(err).startswith(topic) else f"{topic}: {err}"
                raise DatasetError(
                    f"{where}: message at log time {t_msg} ns does not decode: {text}"
                ) from err
            if feedback_time_ns(rec) != t_msg:
                raise DatasetError(
                    f"{where}: {topic} message at t_ns={t_msg} holds a record of "
                    f"t_ns={feedback_time_ns(rec)}"
                )
            found.append(rec)
    return tuple(sorted(found, key=feedback_order))


def _theta(msg: Message, where: str) -> ThetaRecord:
    return ThetaRecord(int(msg[0]), float64_array(msg[1], where))


def _event(msg: Message, where: str) -> EventRecord:
    t_msg, payload = msg
    obj = _json_object(string_data(payload, where).encode(), f"{where} at t_ns={t_msg}")
    kind, t_ns = obj.pop("kind", None), obj.pop("t_ns", None)
    if kind not in EVENT_KINDS or not isinstance(t_ns, int) or t_ns != t_msg:
        raise DatasetError(f"{where}: event {kind!r} at t_ns={t_ns!r} is malformed")
    return EventRecord(t_ns, str(kind), obj)


def _json_object(data: bytes, where: str) -> dict[str, Any]:
    try:
        obj = json.loads(data)
    except (UnicodeDecodeError, json.JSONDecodeError) as err:
        raise DatasetError(f"{where}: not JSON: {err}") from err
    if not isinstance(obj, dict):
        raise DatasetError(f"{where}: not a JSON object")
    return obj
