"""The pieces of a campaign view: shifting a session's times by whole ns (Rerun's import and
the decoded streams alike) and the episode starts as integer sums of rounded durations."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pyarrow as pa
import pytest
import rerun as rr
from rerun.chunk import Chunk
from test_layers import streams_of

from phri_data.errors import ViewerError
from phri_data.viz.campaign import episode_duration_ns
from phri_data.viz.streams import TimedPaths
from phri_data.viz.timeline import LOG_TIME, TIMELINE, retime_chunk

NS = np.array([0, 250_000_000, 1_500_000_000], dtype=np.int64)
OFFSET = 7_300_000_001


def test_retime_with_an_offset_shifts_every_time_index() -> None:
    chunk = Chunk.from_columns(
        "/joint_states/position",
        indexes=[
            rr.TimeColumn(LOG_TIME, duration=NS.astype("m8[ns]")),
            rr.TimeColumn("ros2_timestamp", duration=(NS + 5).astype("m8[ns]")),
            rr.TimeColumn("frame", sequence=[1, 2, 3]),
        ],
        columns=rr.Scalars.columns(scalars=[1.0, 2.0, 3.0]),
    )
    batch = retime_chunk(chunk, OFFSET).to_record_batch()
    assert batch.schema.field(TIMELINE).type == pa.duration("ns")
    assert batch.column(TIMELINE).cast(pa.int64()).to_pylist() == (NS + OFFSET).tolist()
    assert batch.column("ros2_timestamp").cast(pa.int64()).to_pylist() == (NS + 5 + OFFSET).tolist()
    assert batch.column("frame").to_pylist() == [1, 2, 3]  # a sequence is not a time
    unshifted = retime_chunk(chunk).to_record_batch()
    assert unshifted.column(TIMELINE).cast(pa.int64()).to_pylist() == NS.tolist()


def test_shifted_streams_move_every_time_and_nothing_else() -> None:
    pos = np.arange(9, dtype=np.float64).reshape(3, 3)
    base = streams_of(NS, pos)
    path = [np.zeros((2, 3))]
    base = dataclasses.replace(
        base,
        plans={"planned": TimedPaths(NS[:1], path)},
        hand_horizon=TimedPaths(NS[1:2], path),
        theta_t_ns=NS[:2],
        theta=np.ones((2, 2)),
        events=[(250_000_000, {"kind": "replan", "t_ns": 250_000_000})],
    )
    moved = base.shifted(OFFSET)
    np.testing.assert_array_equal(moved.ee_t_ns, NS + OFFSET)
    np.testing.assert_array_equal(moved.ee_pos_world_m, pos)
    np.testing.assert_array_equal(moved.plans["planned"].t_ns, NS[:1] + OFFSET)
    np.testing.assert_array_equal(moved.hand_horizon.t_ns, NS[1:2] + OFFSET)
    np.testing.assert_array_equal(moved.theta_t_ns, NS[:2] + OFFSET)
    assert moved.events == [(250_000_000 + OFFSET, {"kind": "replan", "t_ns": 250_000_000})]
    assert moved.t_range_ns == (OFFSET, int(NS[-1]) + OFFSET)
    assert base.ee_t_ns.tolist() == NS.tolist()  # the original is untouched


def test_episode_starts_are_exact_integer_ns() -> None:
    table = Path("tables/sessions.parquet")
    durations = [episode_duration_ns(0.1, table, "s") for _ in range(1000)]
    assert durations[0] == 100_000_000
    assert sum(durations) == 100_000_000_000  # 1000 × 0.1 s with no float drift
    assert episode_duration_ns(4.3, table, "s") == 4_300_000_000


@pytest.mark.parametrize("bad", [None, float("nan"), 0.0, -1.0, "2"])
def test_a_bad_duration_names_the_session_and_value(bad: object) -> None:
    with pytest.raises(ViewerError, match=r"session 'e1': duration_s is ") as err:
        episode_duration_ns(bad, Path("tables/sessions.parquet"), "e1")
    assert repr(bad) in str(err.value) and "\n" not in str(err.value)
