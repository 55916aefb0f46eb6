"""MCAP messages of the feedback records: /human/comparison, /human/demonstration, /human/estop.

Each record is one std_msgs/msg/String message whose text is compact JSON (no spaces) of every
field of the record, keys sorted, like /events and /human/advice. Arrays are nested lists
(``ndarray.tolist()``): float64 values are written as Python's shortest repr, which reads back
to the same double, and int64 ns as integers, so `decode_feedback` returns arrays equal bit for
bit (dtype float64 / int64, the record's shapes). A standard ROS 2 type was considered for
/human/demonstration (trajectory_msgs/JointTrajectory): it cannot carry the end-effector path
or the features Φ, so all three kinds use the same JSON form (docs/format.md).

The message's log time is `feedback_time_ns`: when the feedback reached the robot (a
comparison's answer, a demonstration's end, an e-stop's press).
"""

from __future__ import annotations

import dataclasses
import json
import typing
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any, Final

import numpy as np

from phri_data.errors import DatasetError, SchemaError
from phri_data.schema import cdr_generic, cdr_read, records
from phri_data.schema.feedback import (
    ESTOP_REASONS,
    QUERY_KINDS,
    ComparisonRecord,
    DemonstrationRecord,
    EStopRecord,
    Feedback,
    feedback_kind,
    feedback_time_ns,
)

FEEDBACK_TOPICS: Final[Mapping[str, str]] = MappingProxyType(
    {
        "comparison": "/human/comparison",
        "demonstration": "/human/demonstration",
        "estop": "/human/estop",
    }
)
"""`feedback_kind` name -> MCAP topic (std_msgs/msg/String, JSON text)."""

RECORD_TYPES: Final[Mapping[str, type[Feedback]]] = MappingProxyType(
    {
        "/human/comparison": ComparisonRecord,
        "/human/demonstration": DemonstrationRecord,
        "/human/estop": EStopRecord,
    }
)
"""MCAP topic -> the record type its messages carry."""


_SCALAR_HINTS: Final[Mapping[str, type]] = MappingProxyType({"int": int, "str": str})
"""Scalar field annotations of the records (``from __future__ import annotations``: strings)."""


def check_feedback(rec: Feedback, where: str = "") -> None:
    """SchemaError naming the field and value unless ``rec`` is a valid record: array shapes
    and dtypes (`records.check_arrays`), int / str scalars, index >= 0, times >= 0 and in
    order, a known query kind / e-stop reason, chosen 0 or 1, as many waypoint times as
    waypoints and EE positions, phi_a and phi_b of one length."""
    prefix = f"{where}: " if where else ""
    records.check_arrays(rec, where)
    problems = _scalar_problems(rec)
    if not problems and rec.index < 0:
        problems.append(("index", f"= {rec.index} is negative"))
    if not problems and isinstance(rec, ComparisonRecord):
        problems += _comparison_problems(rec)
    elif not problems and isinstance(rec, DemonstrationRecord):
        if rec.t_start_ns < 0:
            problems.append(("t_start_ns", f"= {rec.t_start_ns} is negative"))
        if rec.t_end_ns < rec.t_start_ns:
            problems.append(("t_end_ns", f"= {rec.t_end_ns} is before t_start_ns"))
        problems += _path_problems(rec.waypoint_t_ns, rec.waypoints_rad, rec.ee_path_world_m, "")
    elif not problems and isinstance(rec, EStopRecord):
        if rec.t_ns < 0:
            problems.append(("t_ns", f"= {rec.t_ns} is negative"))
        if rec.reason not in ESTOP_REASONS:
            problems.append(("reason", f"= {rec.reason!r} is not one of {ESTOP_REASONS}"))
    if problems:
        field_name, what = problems[0]
        raise SchemaError(f"{prefix}{type(rec).__name__}.{field_name} {what}")


def _scalar_problems(rec: Feedback) -> list[tuple[str, str]]:
    """Scalar fields of another type than their annotation (bool is not an int here)."""
    out = []
    for f in dataclasses.fields(rec):
        v, hint = getattr(rec, f.name), _SCALAR_HINTS.get(f.type if isinstance(f.type, str) else "")
        if hint is int and (isinstance(v, bool) or not isinstance(v, int | np.integer)):
            out.append((f.name, f"= {v!r} is not an int"))
        elif hint is str and not isinstance(v, str):
            out.append((f.name, f"= {v!r} is not a str"))
    return out


def _comparison_problems(rec: ComparisonRecord) -> list[tuple[str, str]]:
    out: list[tuple[str, str]] = []
    if rec.t_ns < 0:
        out.append(("t_ns", f"= {rec.t_ns} is negative"))
    if rec.response_time_ns <= 0:
        out.append(("response_time_ns", f"= {rec.response_time_ns} is not positive"))
    if rec.query not in QUERY_KINDS:
        out.append(("query", f"= {rec.query!r} is not one of {QUERY_KINDS}"))
    if rec.chosen not in (0, 1):
        out.append(("chosen", f"= {rec.chosen!r} is not 0 (path A) or 1 (path B)"))
    if rec.phi_a.shape != rec.phi_b.shape:
        out.append(("phi_b", f"has shape {rec.phi_b.shape}, phi_a {rec.phi_a.shape}"))
    out += _path_problems(rec.waypoint_t_a_ns, rec.waypoints_a_rad, rec.ee_path_a_world_m, "_a")
    out += _path_problems(rec.waypoint_t_b_ns, rec.waypoints_b_rad, rec.ee_path_b_world_m, "_b")
    return out


def _path_problems(
    t_ns: records.I64, waypoints: records.F64, ee_path: records.F64, suffix: str
) -> list[tuple[str, str]]:
    w = len(t_ns)
    out: list[tuple[str, str]] = []
    if len(waypoints) != w:
        out.append((f"waypoints{suffix}_rad", f"has {len(waypoints)} rows for {w} waypoint times"))
    if len(ee_path) != w:
        out.append((f"ee_path{suffix}_world_m", f"has {len(ee_path)} rows for {w} waypoint times"))
    return out


def feedback_json(rec: Feedback) -> str:
    """Compact JSON of every field of a checked record, keys sorted (the message text)."""
    check_feedback(rec)
    values = {f.name: _plain(getattr(rec, f.name)) for f in dataclasses.fields(rec)}
    return json.dumps(values, sort_keys=True, separators=(",", ":"), allow_nan=False)


def _plain(value: object) -> object:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.integer):
        return int(value)
    return value


def feedback_message(rec: Feedback) -> tuple[str, int, bytes]:
    """(topic, log time ns = `feedback_time_ns`, std_msgs/String CDR payload) of a record."""
    topic = FEEDBACK_TOPICS[feedback_kind(rec)]
    return topic, feedback_time_ns(rec), cdr_generic.encode_string(feedback_json(rec))


def decode_feedback(topic: str, data: bytes) -> Feedback:
    """The record of one feedback message (the exact inverse of `feedback_message`).

    DatasetError naming the topic when the topic is not a feedback topic or the payload is not
    a String holding a valid record of the topic's kind.
    """
    cls = RECORD_TYPES.get(topic)
    if cls is None:
        raise DatasetError(f"{topic!r} is not a feedback topic; topics: {', '.join(RECORD_TYPES)}")
    text = cdr_read.string_data(data, topic)
    try:
        values = json.loads(text)
    except ValueError as err:
        raise DatasetError(f"{topic}: payload is not JSON: {text[:80]!r}") from err
    if not isinstance(values, dict):
        raise DatasetError(f"{topic}: payload is not a JSON object: {text[:80]!r}")
    try:
        rec = record_from_values(cls, values)
        check_feedback(rec)
    except SchemaError as err:
        raise DatasetError(f"{topic}: {err}") from err
    return rec


def record_from_values(cls: type[Feedback], values: Mapping[str, Any]) -> Feedback:
    """A record of ``cls`` from plain values (JSON lists or arrays per array field); arrays get
    the field's dtype and, for an empty variable-length axis, its fixed trailing dimensions.
    SchemaError naming the field when a field is missing, unknown or of the wrong type."""
    fields = dataclasses.fields(cls)
    names = {f.name for f in fields}
    missing, extra = sorted(names - set(values)), sorted(set(values) - names)
    if missing or extra:
        raise SchemaError(f"{cls.__name__}: missing fields {missing}, unknown fields {extra}")
    hints = typing.get_type_hints(cls)
    kwargs: dict[str, Any] = {}
    for f in fields:
        v, hint = values[f.name], hints[f.name]
        shape = f.metadata.get(records.SHAPE_KEY)
        if shape is not None:
            dtype = np.int64 if hint == records.I64 else np.float64
            kwargs[f.name] = _array(v, dtype, shape, f"{cls.__name__}.{f.name}")
        elif not isinstance(v, hint) or isinstance(v, bool):
            raise SchemaError(f"{cls.__name__}.{f.name} must be {hint.__name__}, got {v!r}")
        else:
            kwargs[f.name] = v
    return cls(**kwargs)


def _array(
    value: object, dtype: type[np.generic], shape: tuple[int | None, ...], what: str
) -> np.ndarray[Any, Any]:
    try:
        raw = np.asarray(value)
        a = raw.astype(dtype, casting="safe" if dtype is np.int64 and raw.size else "unsafe")
    except (TypeError, ValueError, OverflowError) as err:
        raise SchemaError(f"{what} is not a {np.dtype(dtype).name} array: {value!r}") from err
    if a.size == 0 and len(shape) > 1:
        a = a.reshape(0, *(d or 0 for d in shape[1:]))
    return a
