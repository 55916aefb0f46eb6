"""The viewer's one time axis (a duration timeline in session seconds), the ‖τ_H‖ panel of a
session without a wrench, and the default layout's time panel and force panel title."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.chunk import Chunk
from rrd_read import blueprint_values, index_types, recording_chunks, series
from test_layers import streams_of

from phri_data.viz.blueprint import FORCE_PANEL_NAMES, default_blueprint
from phri_data.viz.layers import joint_torque_entity, send_force
from phri_data.viz.streams import SessionStreams
from phri_data.viz.timeline import LOG_TIME, TIMELINE, retime_chunk, time_column

NS = np.array([0, 250_000_000, 1_500_000_000], dtype=np.int64)


def test_time_column_is_a_duration_in_session_ns() -> None:
    column = time_column(NS)
    assert column.timeline_name() == TIMELINE
    times = column.as_arrow_array()
    assert times.type == pa.duration("ns")
    assert times.cast(pa.int64()).to_pylist() == NS.tolist()


def _chunk(publish_ns: np.ndarray, stamp_ns: np.ndarray) -> Chunk:
    return Chunk.from_columns(
        "/joint_states/position",
        indexes=[
            rr.TimeColumn(LOG_TIME, duration=NS.astype("m8[ns]")),
            rr.TimeColumn("message_publish_time", duration=publish_ns.astype("m8[ns]")),
            rr.TimeColumn("ros2_timestamp", duration=stamp_ns.astype("m8[ns]")),
        ],
        columns=rr.Scalars.columns(scalars=[1.0, 2.0, 3.0]),
    )


def test_retime_renames_the_log_time_and_drops_equal_clocks() -> None:
    other = NS + 7
    out = retime_chunk(_chunk(NS.copy(), other))
    assert sorted(out.timeline_names) == sorted([TIMELINE, "ros2_timestamp"])
    batch = out.to_record_batch()
    assert batch.schema.field(TIMELINE).type == pa.duration("ns")
    assert batch.column(TIMELINE).cast(pa.int64()).to_pylist() == NS.tolist()
    assert batch.column("ros2_timestamp").cast(pa.int64()).to_pylist() == other.tolist()
    assert [r[0] for r in batch.column("Scalars:scalars").to_pylist()] == [1.0, 2.0, 3.0]
    assert out.entity_path == "/joint_states/position"

    same = retime_chunk(_chunk(NS.copy(), NS.copy()))
    assert same.timeline_names == [TIMELINE]


def test_retime_leaves_static_chunks_alone() -> None:
    static = Chunk.from_columns("/s", indexes=[], columns=rr.Scalars.columns(scalars=[4.0]))
    out = retime_chunk(static)
    assert out.is_static and out.timeline_names == []


def _record(tmp_path: Path, streams: SessionStreams) -> Path:
    rrd = tmp_path / "t.rrd"
    rec = rr.RecordingStream("phri-data-test", recording_id="t")
    rec.save(rrd)
    send_force(rec, streams)
    rec.flush(timeout_sec=30.0)
    rec.disconnect()
    return rrd


def test_joint_torque_panel_holds_the_norms_on_the_session_axis(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    t = np.arange(50, dtype=np.int64) * 100_000_000  # 5 s at 10 Hz
    tau = rng.normal(0.0, 4.0, (50, 7))
    tau[::3] = 0.0  # rows without interaction, as an imported session has
    base = streams_of(t, np.zeros((50, 3)))
    streams = dataclasses.replace(
        base,
        wrench_t_ns=t,
        wrench_ee_N=np.zeros((50, 6)),
        tau_human_t_ns=t,
        tau_human_Nm=tau,
    )
    chunks = recording_chunks(_record(tmp_path, streams))
    entities = {c.entity_path for c in chunks}
    assert "/world/human/force" not in entities and "/plots/force/magnitude" not in entities
    times, total = series(chunks, joint_torque_entity("total"), "Scalars:scalars", TIMELINE)
    np.testing.assert_array_equal(times, t)
    np.testing.assert_allclose([v[0] for v in total], np.linalg.norm(tau, axis=1), rtol=1e-12)
    for j in range(7):
        entity = joint_torque_entity(f"joint_{j + 1}")
        times, values = series(chunks, entity, "Scalars:scalars", TIMELINE)
        np.testing.assert_array_equal(times, t)
        np.testing.assert_allclose([v[0] for v in values], np.abs(tau[:, j]), rtol=1e-12)
    for entity, timelines in index_types(chunks).items():
        assert timelines == {TIMELINE: pa.duration("ns")}, entity


def test_a_session_with_a_wrench_keeps_the_force_panel(tmp_path: Path) -> None:
    t = np.arange(20, dtype=np.int64) * 1_000_000
    wrench = np.zeros((20, 6))
    wrench[:, 0] = np.linspace(0.0, 19.0, 20)
    base = streams_of(t, np.zeros((20, 3)))
    streams = dataclasses.replace(
        base, wrench_t_ns=t, wrench_ee_N=wrench, tau_human_t_ns=t, tau_human_Nm=np.ones((20, 7))
    )
    chunks = recording_chunks(_record(tmp_path, streams))
    times, values = series(chunks, "/plots/force/magnitude", "Scalars:scalars", TIMELINE)
    np.testing.assert_array_equal(times, t)
    np.testing.assert_allclose([v[0] for v in values], wrench[:, 0])
    assert not {c.entity_path for c in chunks} & {joint_torque_entity("total")}


def test_blueprint_opens_on_the_session_timeline(tmp_path: Path) -> None:
    for force, title in FORCE_PANEL_NAMES.items():
        path = tmp_path / f"{force}.rbl"
        default_blueprint(["efficiency", "cup"], force).save("phri-data", path)
        assert blueprint_values(path, "TimePanelBlueprint:timeline") == [TIMELINE]
        names = blueprint_values(path, "ViewBlueprint:display_name")
        assert title in names and "θ̂ cup" in names
    assert len(set(FORCE_PANEL_NAMES.values())) == 2
