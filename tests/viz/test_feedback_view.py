"""`phri view` of a session with comparisons, demonstrations and e-stops: the .rrd holds the
feedback entities with their rows, colours and radii (the chosen path highlighted) and the
timeline lines; a session without feedback has exactly the entities it had before. The session
MCAPs are written by the project's writer (`SessionMcapWriter`), read back with rerun-sdk."""

from __future__ import annotations

import colorsys
import dataclasses
from pathlib import Path

import numpy as np
import pytest
from rrd_read import recording_chunks, series
from test_layers import streams_of
from twin_writer import twin_writer

from phri_data.cli.main import main
from phri_data.errors import ViewerError
from phri_data.recorders.sink import write_feedback
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.feedback import ComparisonRecord, DemonstrationRecord, EStopRecord
from phri_data.schema.records import PlanRecord, StepBlock
from phri_data.store.mcapfile.scan import McapScan
from phri_data.viz.campaign import Episode, placed_episode
from phri_data.viz.feedback_layers import (
    CHOSEN_RADIUS_M,
    COMPARISON_ENTITY,
    DEMONSTRATION_ENTITY,
    ESTOP_ENTITY,
    FEEDBACK_LOG,
    OTHER_RADIUS_M,
    PATH_COLORS,
    SHOWN_RADIUS_M,
    dimmed,
)
from phri_data.viz.feedback_streams import decode_feedback_topics
from phri_data.viz.layers import matrix_to_quat
from phri_data.viz.timeline import TIMELINE

NS = 1_000_000_000
SECONDS = 3
FEEDBACK_ENTITIES = {COMPARISON_ENTITY, DEMONSTRATION_ENTITY, ESTOP_ENTITY, FEEDBACK_LOG}
FEEDBACK_TOPIC_ENTITIES = {"/human/comparison", "/human/demonstration", "/human/estop"}
"""What Rerun's own MCAP importer may make of the feedback topics (left to it, as any topic)."""


def _joint_path(n: int) -> np.ndarray:
    """A smooth joint path (n, 7) rad: every joint sweeps 0.4 rad."""
    s = np.linspace(0.0, 1.0, n)[:, None]
    return np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8]) + 0.4 * s


def _path(kin: ArmKinematics, n: int, shift_m: float) -> tuple[np.ndarray, np.ndarray]:
    """(joint path (n, 7) rad, its EE path (n, 3) m raised by ``shift_m``)."""
    q = _joint_path(n)
    return q, kin.ee_positions(q) + np.array([0.0, 0.0, shift_m])


def _feedback(kin: ArmKinematics) -> list[ComparisonRecord | DemonstrationRecord | EStopRecord]:
    q, ee_a = _path(kin, 12, 0.0)
    _, ee_b = _path(kin, 9, 0.1)
    times = np.arange(12, dtype=np.int64) * 100_000_000
    phi = np.array([0.3, 0.7])

    def comparison(index: int, t_ns: int, chosen: int, query: str) -> ComparisonRecord:
        return ComparisonRecord(
            index=index,
            t_ns=t_ns,
            response_time_ns=1_400_000_000,
            query=query,
            chosen=chosen,
            waypoints_a_rad=q,
            waypoint_t_a_ns=times,
            ee_path_a_world_m=ee_a,
            phi_a=phi,
            waypoints_b_rad=q[:9],
            waypoint_t_b_ns=times[:9],
            ee_path_b_world_m=ee_b,
            phi_b=phi[::-1].copy(),
        )

    demo = DemonstrationRecord(
        index=0,
        t_start_ns=0,
        t_end_ns=1_100_000_000,
        waypoints_rad=q,
        waypoint_t_ns=times,
        ee_path_world_m=ee_a,
        phi=phi,
    )
    stop = EStopRecord(
        index=0, t_ns=2_500_000_000, reason="keep-out", q_rad=q[-1], ee_pos_world_m=ee_a[-1]
    )
    # the comparisons come after the task: answered past its last sample
    return [demo, stop, comparison(0, 3 * NS, 1, "active"), comparison(1, 5 * NS, 0, "random")]


def write_session(path: Path, kin: ArmKinematics, with_feedback: bool) -> Path:
    """A 3 s session MCAP (steps, one plan) of task ``cup``, with or without feedback."""
    q = _joint_path(SECONDS * 1000)
    ee, rot = kin.ee_poses(q)
    quat = matrix_to_quat(rot)
    t = np.arange(q.shape[0], dtype=np.int64) * 1_000_000
    zeros7 = np.zeros_like(q)
    facts = {"session_id": path.stem, "task": "cup", "source": "simulation", "duration_s": "3.0"}
    with twin_writer(path, kin, facts) as w:
        plan_q = q[::300]
        w.write_plan(
            PlanRecord(
                t_ns=0,
                kind="planned",
                waypoints_rad=plan_q,
                waypoint_t_ns=t[::300],
                ee_path_world_m=kin.ee_positions(plan_q),
                theta=np.array([1.0]),
            )
        )
        for sec in range(SECONDS):
            rows = slice(1000 * sec, 1000 * (sec + 1))
            w.write_steps(
                StepBlock(
                    t_ns=t[rows],
                    q_rad=q[rows],
                    qd_rad_s=zeros7[rows],
                    tau_cmd_Nm=zeros7[rows],
                    ee_pos_world_m=ee[rows],
                    ee_quat_world_xyzw=quat[rows],
                    wrench_ee_N=np.zeros((1000, 6)),
                    tau_human_Nm=zeros7[rows],
                )
            )
            w.flush()
        for rec in _feedback(kin) if with_feedback else []:
            write_feedback(w, rec)
    return path


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


@pytest.fixture(scope="module")
def views(tmp_path_factory: pytest.TempPathFactory, kin: ArmKinematics) -> dict[str, Path]:
    """`phri view --save` of the session with feedback and of the same without."""
    out = tmp_path_factory.mktemp("feedback-view")
    rrds = {}
    for name, with_feedback in (("feedback", True), ("plain", False)):
        mcap = write_session(out / f"{name}.mcap", kin, with_feedback)
        rrds[name] = out / f"{name}.rrd"
        assert main(["view", str(mcap), "--save", str(rrds[name])]) == 0
    return rrds


def _rows(rrd: Path, entity: str, component: str) -> tuple[np.ndarray, list[object]]:
    return series(recording_chunks(rrd), entity, component, TIMELINE)


def _saturation(rgba: int) -> float:
    r, g, b = ((rgba >> shift) & 0xFF for shift in (24, 16, 8))
    return colorsys.rgb_to_hsv(r / 255, g / 255, b / 255)[1]


def _packed(rgb: tuple[int, int, int]) -> int:
    r, g, b = rgb
    return (r << 24) | (g << 16) | (b << 8) | 0xFF


def test_comparison_pairs_are_shown_then_the_chosen_one_highlighted(
    views: dict[str, Path], kin: ArmKinematics
) -> None:
    rrd = views["feedback"]
    t, strips = _rows(rrd, COMPARISON_ENTITY, "LineStrips3D:strips")
    _, colors = _rows(rrd, COMPARISON_ENTITY, "LineStrips3D:colors")
    _, radii = _rows(rrd, COMPARISON_ENTITY, "LineStrips3D:radii")
    assert t.tolist() == [3 * NS, 4_400_000_000, 5 * NS, 6_400_000_000]
    assert [len(row) for row in strips] == [2, 2, 2, 2]
    (a, b) = strips[0]
    np.testing.assert_allclose(a, _path(kin, 12, 0.0)[1], atol=1e-6)  # stored as float32
    np.testing.assert_allclose(b, _path(kin, 9, 0.1)[1], atol=1e-6)
    shown = [PATH_COLORS["A"], PATH_COLORS["B"]]
    assert colors[0] == colors[2] == [_packed(c) for c in shown]
    assert radii[0] == radii[2] == pytest.approx([SHOWN_RADIUS_M] * 2)
    # comparison 0 chose B, comparison 1 chose A
    for row, chosen in ((1, 1), (3, 0)):
        other = 1 - chosen
        names = "AB"
        assert radii[row][chosen] == pytest.approx(CHOSEN_RADIUS_M)
        assert radii[row][other] == pytest.approx(OTHER_RADIUS_M)
        assert colors[row][chosen] == _packed(PATH_COLORS[names[chosen]])
        assert colors[row][other] == _packed(dimmed(PATH_COLORS[names[other]]))
        other_hue = _saturation(_packed(PATH_COLORS[names[other]]))
        assert _saturation(colors[row][other]) < 0.6 * other_hue


def test_demonstration_estop_and_timeline_lines(views: dict[str, Path], kin: ArmKinematics) -> None:
    rrd = views["feedback"]
    t, strips = _rows(rrd, DEMONSTRATION_ENTITY, "LineStrips3D:strips")
    assert t.tolist() == [0]
    np.testing.assert_allclose(strips[0][0], _path(kin, 12, 0.0)[1], atol=1e-6)
    t, points = _rows(rrd, ESTOP_ENTITY, "Points3D:positions")
    assert t.tolist() == [2_500_000_000]
    np.testing.assert_allclose(points[0][0], _path(kin, 12, 0.0)[1][-1], atol=1e-6)
    _, labels = _rows(rrd, ESTOP_ENTITY, "Points3D:labels")
    assert labels == [["e-stop 0 (keep-out)"]]
    t, text = _rows(rrd, FEEDBACK_LOG, "TextLog:text")
    assert t.tolist() == [1_100_000_000, 2_500_000_000, 4_400_000_000, 6_400_000_000]
    assert text == [
        ["demonstration 0: 0.0–1.1 s"],
        ["e-stop 0 (keep-out)"],
        ["comparison 0: chose B (active query, 1.4 s)"],
        ["comparison 1: chose A (random query, 1.4 s)"],
    ]
    _, level = _rows(rrd, FEEDBACK_LOG, "TextLog:level")
    assert level == [["INFO"], ["WARN"], ["INFO"], ["INFO"]]


def _entities(rrd: Path) -> set[str]:
    return {chunk.entity_path for chunk in recording_chunks(rrd)}


def _info(rrd: Path) -> str:
    for chunk in recording_chunks(rrd):
        batch = chunk.to_record_batch()
        if chunk.entity_path == "/session/info" and "TextDocument:text" in batch.schema.names:
            return str(batch.column("TextDocument:text").to_pylist()[-1][0])
    raise AssertionError("no /session/info")


def test_the_info_panel_counts_the_records_per_kind(views: dict[str, Path]) -> None:
    assert "## Feedback\n\n- comparison: 2\n- demonstration: 1\n- estop: 1\n" in _info(
        views["feedback"]
    )
    assert "## Feedback" not in _info(views["plain"])


def test_a_session_without_feedback_views_as_before(views: dict[str, Path]) -> None:
    with_feedback, plain = _entities(views["feedback"]), _entities(views["plain"])
    assert with_feedback >= FEEDBACK_ENTITIES
    assert not plain & FEEDBACK_ENTITIES
    added = with_feedback - plain
    assert added - FEEDBACK_ENTITIES <= FEEDBACK_TOPIC_ENTITIES, sorted(added)
    assert plain <= with_feedback


def test_a_malformed_feedback_message_names_topic_and_time() -> None:
    scan = McapScan(path=Path("s.mcap"), file_bytes=0, messages={"/human/estop": [(7, b"x")]})
    expected = r"^s\.mcap: message at log time 7 ns does not decode: /human/estop: "
    with pytest.raises(ViewerError, match=expected):
        decode_feedback_topics(scan)


def test_campaign_shift_moves_the_feedback_and_keeps_the_records(kin: ArmKinematics) -> None:
    t = np.arange(3, dtype=np.int64) * NS
    records = tuple(_feedback(kin))
    streams = dataclasses.replace(streams_of(t, np.zeros((3, 3))), feedback=records)
    assert streams.t_range_ns == (0, 6_400_000_000)  # the last answer, after the last sample
    moved = streams.shifted(10 * NS).shifted(NS)
    assert moved.feedback is records and moved.feedback_offset_ns == 11 * NS
    assert moved.t_range_ns == (11 * NS, 17_400_000_000)


def test_a_campaign_episode_lasts_until_its_last_feedback(kin: ArmKinematics) -> None:
    t = np.arange(3, dtype=np.int64) * NS
    plain = streams_of(t, np.zeros((3, 3)))
    episode = Episode(0, "s", Path("s.mcap"), 0, 3 * NS, {})
    assert placed_episode(episode, 2 * NS, plain) == dataclasses.replace(episode, start_ns=2 * NS)
    asked_after = dataclasses.replace(plain, feedback=tuple(_feedback(kin)))
    placed = placed_episode(episode, 2 * NS, asked_after)
    assert (placed.start_ns, placed.duration_ns) == (2 * NS, 6_400_000_000)
