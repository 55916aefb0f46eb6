"""The feedback codec: every field of every kind survives record -> CDR -> record bit for bit,
the payload is a std_msgs/String of sorted compact JSON, and bad records or payloads fail with
one line naming the topic, field and value."""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Callable

import numpy as np
import pytest

from phri_data.errors import DatasetError, SchemaError
from phri_data.schema import cdr_generic, cdr_read
from phri_data.schema.feedback import (
    ComparisonRecord,
    EStopRecord,
    Feedback,
    feedback_kind,
    feedback_time_ns,
)
from phri_data.schema.feedback_codec import FEEDBACK_TOPICS, decode_feedback, feedback_message

MakeFeedback = Callable[..., list[Feedback]]


def assert_same_record(got: Feedback, want: Feedback) -> None:
    """Same type, equal scalars, arrays with the same dtype, shape and bits."""
    assert type(got) is type(want)
    for f in dataclasses.fields(want):
        a, b = getattr(got, f.name), getattr(want, f.name)
        if isinstance(b, np.ndarray):
            assert isinstance(a, np.ndarray), f.name
            assert a.dtype == b.dtype and a.shape == b.shape, f.name
            assert a.tobytes() == b.tobytes(), f.name
        else:
            assert type(a) is type(b) and a == b, f.name


def test_every_kind_round_trips_exactly(make_feedback: MakeFeedback) -> None:
    records = make_feedback(seed=3)
    assert {feedback_kind(r) for r in records} == set(FEEDBACK_TOPICS)
    for rec in records:
        topic, log_time, payload = feedback_message(rec)
        assert topic == FEEDBACK_TOPICS[feedback_kind(rec)]
        assert log_time == feedback_time_ns(rec)
        assert_same_record(decode_feedback(topic, payload), rec)


def test_awkward_floats_and_an_empty_path_round_trip(make_feedback: MakeFeedback) -> None:
    rec = next(r for r in make_feedback() if isinstance(r, ComparisonRecord) and r.index == 1)
    assert rec.waypoints_a_rad.shape == (0, 7)
    awkward = np.array([-0.0, 5e-324, 0.1 + 0.2, np.nextafter(1.0, 2.0)])
    rec = dataclasses.replace(rec, phi_a=awkward, phi_b=-awkward)
    topic, _, payload = feedback_message(rec)
    back = decode_feedback(topic, payload)
    assert_same_record(back, rec)
    assert isinstance(back, ComparisonRecord) and np.signbit(back.phi_a[0])


def test_payload_is_sorted_compact_json_in_a_string(make_feedback: MakeFeedback) -> None:
    stop = next(r for r in make_feedback() if isinstance(r, EStopRecord))
    topic, _, payload = feedback_message(stop)
    assert payload == cdr_generic.encode_string(cdr_read.string_data(payload, topic))
    text = cdr_read.string_data(payload, topic)
    values = json.loads(text)
    assert list(values) == sorted(values) == ["ee_pos_world_m", "index", "q_rad", "reason", "t_ns"]
    assert " " not in text and values["reason"] == "keep-out"
    assert feedback_message(stop) == (topic, stop.t_ns, payload)  # deterministic


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"query": "guess"}, "ComparisonRecord.query = 'guess'"),
        ({"chosen": 2}, "ComparisonRecord.chosen = 2"),
        ({"chosen": True}, "ComparisonRecord.chosen = True is not an int"),
        ({"index": -1}, "ComparisonRecord.index = -1 is negative"),
        ({"response_time_ns": 0}, "ComparisonRecord.response_time_ns = 0"),
        ({"phi_b": np.zeros(3)}, "ComparisonRecord.phi_b"),
        ({"waypoint_t_a_ns": np.zeros(2, np.int64)}, "ComparisonRecord.waypoints_a_rad"),
        ({"phi_a": np.array([np.nan, 0, 0, 0])}, "ComparisonRecord.phi_a[0] = nan"),
    ],
)
def test_a_bad_record_is_refused_naming_field_and_value(
    make_feedback: MakeFeedback, change: dict[str, object], needle: str
) -> None:
    rec = next(r for r in make_feedback() if isinstance(r, ComparisonRecord))
    with pytest.raises(SchemaError) as err:
        feedback_message(dataclasses.replace(rec, **change))  # type: ignore[arg-type]
    assert needle in str(err.value) and "\n" not in str(err.value)


def test_a_bad_payload_is_a_dataset_error_naming_the_topic(make_feedback: MakeFeedback) -> None:
    stop = next(r for r in make_feedback() if isinstance(r, EStopRecord))
    topic, _, payload = feedback_message(stop)
    text = cdr_read.string_data(payload, topic)
    bad = {
        "not json": "{",
        "missing field": json.dumps({k: v for k, v in json.loads(text).items() if k != "q_rad"}),
        "bad reason": text.replace("keep-out", "bored"),
        "float index": text.replace('"index":0', '"index":0.5'),
        "short q": json.dumps({**json.loads(text), "q_rad": [0.0]}),
    }
    for what, body in bad.items():
        with pytest.raises(DatasetError, match="/human/estop") as err:
            decode_feedback(topic, cdr_generic.encode_string(body))
        assert "\n" not in str(err.value), what
    with pytest.raises(DatasetError, match="not a feedback topic"):
        decode_feedback("/events", payload)
    with pytest.raises(DatasetError, match="/human/comparison"):
        decode_feedback("/human/comparison", payload)  # an e-stop on the comparison topic


def test_float_waypoint_times_are_refused() -> None:
    text = json.dumps(
        {
            "index": 0,
            "t_start_ns": 0,
            "t_end_ns": 1,
            "waypoints_rad": [[0.0] * 7],
            "waypoint_t_ns": [0.5],
            "ee_path_world_m": [[0.0] * 3],
            "phi": [1.0],
        }
    )
    with pytest.raises(DatasetError, match="waypoint_t_ns"):
        decode_feedback("/human/demonstration", cdr_generic.encode_string(text))
