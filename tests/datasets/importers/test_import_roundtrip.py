"""Round trip: joint angles and torques in the MCAP (mcap + mcap_ros2 readers) and in Parquet
equal the CSV values; effort and interaction time equal values hand-computed from the CSV."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from study_files import corl_force, corl_tracked, hri_force, hri_tracked

from phri_data.importers.run import ImportResult
from phri_data.learners.observations import logged_samples
from phri_data.robot.description import STUDY_JOINT_OFFSET_RAD
from phri_data.robot.kinematics import ArmKinematics
from phri_data.store.tables import read_steps_table

# (fixture, session id, study folder fixture, file stem, participant or None for CoRL)
CASES = [
    ("corl_full", "corl2017-p01-cup-B1", "corl_folder", "11B1", None),
    ("corl_full", "corl2017-p03-laptop-A2", "corl_folder", "33A2", None),
    ("hri_full", "hri2018-p03-cup-table-A1", "hri_folder", "32A1", 3),  # logged twice
    ("hri_full", "hri2018-p10-hri-table-B2", "hri_folder", "101B2", 10),
]


def _csv(folder: Path, stem: str, participant: int | None) -> tuple[np.ndarray, ...]:
    if participant is None:
        return (*corl_tracked(folder, stem), *corl_force(folder, stem))
    return (*hri_tracked(folder, stem), *hri_force(folder, stem, participant))


def _ms_ns(t_s: np.ndarray) -> np.ndarray:
    return np.round(t_s * 1000).astype(np.int64) * 1_000_000


def _decoded(path: Path, topics: tuple[str, ...]) -> dict[str, list[tuple[int, Any]]]:
    out: dict[str, list[tuple[int, Any]]] = {t: [] for t in topics}
    with path.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, msg in reader.iter_decoded_messages(topics=list(topics)):
            out[channel.topic].append((message.log_time, msg))
    return out


@pytest.mark.parametrize(("which", "sid", "folder_fixture", "stem", "participant"), CASES)
def test_angles_and_torques_round_trip(
    which: str,
    sid: str,
    folder_fixture: str,
    stem: str,
    participant: int | None,
    request: pytest.FixtureRequest,
) -> None:
    result: ImportResult = request.getfixturevalue(which)
    folder: Path = request.getfixturevalue(folder_fixture)
    t_q, q_study, t_tau, tau = _csv(folder, stem, participant)
    q_urdf = q_study + STUDY_JOINT_OFFSET_RAD
    # Parquet steps table
    read_sid, steps = read_steps_table(result.out_dir / "tables" / "steps" / f"{sid}.parquet")
    assert read_sid == sid
    rows_q = np.searchsorted(steps.t_ns, _ms_ns(t_q))
    rows_tau = np.searchsorted(steps.t_ns, _ms_ns(t_tau))
    np.testing.assert_array_equal(steps.t_ns[rows_q], _ms_ns(t_q))
    np.testing.assert_array_equal(steps.t_ns[rows_tau], _ms_ns(t_tau))
    np.testing.assert_array_equal(steps.q_rad[rows_q], q_urdf)
    np.testing.assert_allclose(steps.q_rad[rows_q] - STUDY_JOINT_OFFSET_RAD, q_study, atol=1e-12)
    # the person's applied torque: the negative of what the Jaco sensed and logged
    np.testing.assert_array_equal(steps.tau_human_Nm[rows_tau], -tau)
    others = np.setdiff1d(np.arange(len(steps)), rows_tau)
    assert np.all(steps.tau_human_Nm[others] == 0.0)
    assert len(steps) == len(np.union1d(_ms_ns(t_q), _ms_ns(t_tau)))
    # the 10 Hz observation path: one interaction sample per logged force row
    obs = logged_samples(steps)
    assert sum(o.interacting for o in obs) == len(tau)
    # MCAP, read back with the mcap + mcap_ros2 readers
    topics = ("/joint_states", "/human/joint_torque", "/tf", "/learner/theta", "/plan")
    msgs = _decoded(result.out_dir / "sessions" / f"{sid}.mcap", topics)
    js = {t: np.array(m.position) for t, m in msgs["/joint_states"]}
    effort = {t: np.array(m.effort) for t, m in msgs["/human/joint_torque"]}
    assert len(js) == len(effort) == len(steps) == len(msgs["/tf"])  # /tf on every row
    np.testing.assert_array_equal(np.array([js[t] for t in _ms_ns(t_q)]), q_urdf)
    np.testing.assert_array_equal(np.array([effort[t] for t in _ms_ns(t_tau)]), -tau)
    assert msgs["/learner/theta"] and msgs["/plan"]
    for t, m in msgs["/joint_states"][:3]:
        assert m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec == t
        assert list(m.name) == [f"j2s7s300_joint_{i}" for i in range(1, 8)]


@pytest.mark.parametrize(("which", "sid", "folder_fixture", "stem", "participant"), CASES)
def test_effort_and_interaction_time_match_hand_computation(
    which: str,
    sid: str,
    folder_fixture: str,
    stem: str,
    participant: int | None,
    request: pytest.FixtureRequest,
) -> None:
    """The study's definitions, by hand: every (counted) force row is one 0.1 s sample; effort
    sums the 2-norm, or the absolute values, of its 7 torques."""
    result: ImportResult = request.getfixturevalue(which)
    folder: Path = request.getfixturevalue(folder_fixture)
    row = next(r for r in result.rows if r["session_id"] == sid)
    _, _, _, tau = _csv(folder, stem, participant)
    assert row["effort_l2_Nm"] == pytest.approx(float(np.sqrt((tau**2).sum(axis=1)).sum()))
    assert row["effort_abs_Nm"] == pytest.approx(float(np.abs(tau).sum()))
    assert row["interaction_time_s"] == pytest.approx(0.1 * tau.shape[0])
    if participant is not None and participant <= 7:
        logged = np.loadtxt(folder / "force" / f"force{stem}.csv", delimiter=",", ndmin=2)
        assert row["interaction_time_s"] == pytest.approx(0.05 * len(logged))


def test_task_cost_is_the_study_feature_sum_on_the_twin(
    corl_full: ImportResult, corl_folder: Path
) -> None:
    """table task: Σ over tracked samples 1..N-1 of the EE (link 7) height, with q3 + π."""
    kin = ArmKinematics()
    row = next(r for r in corl_full.rows if r["session_id"] == "corl2017-p02-table-B1")
    _, q = corl_tracked(corl_folder, "22B1")
    z = [kin.ee_position(qi + STUDY_JOINT_OFFSET_RAD)[2] for qi in q[1:]]
    assert row["task_cost"] == pytest.approx(float(np.sum(z)), rel=1e-12)
    eff = float(np.sum(np.diff(q, axis=0) ** 2))
    assert row["efficiency_cost"] == pytest.approx(eff, rel=1e-12)


def test_metadata_names_participant_condition_and_sources(corl_full: ImportResult) -> None:
    sid = "corl2017-p01-cup-B1"
    with (corl_full.out_dir / "sessions" / f"{sid}.mcap").open("rb") as f:
        reader = make_reader(f)
        meta = next(m for m in reader.iter_metadata() if m.name == "session").metadata
        attachment = next(iter(reader.iter_attachments()))
    assert meta["participant"] == "1" and meta["study_task"] == "1" and meta["task"] == "cup"
    assert meta["method"] == "B" and meta["attempt"] == "1" and meta["learner"] == "map"
    assert meta["condition"] == "impedance control + online learning of the objective"
    assert json.loads(meta["theta_star"]) == [1.0, 1.0]
    assert json.loads(meta["theta_final"]) == [1.0, 0.921898]
    sources = json.loads(meta["source_files"])
    assert set(sources) == {
        "deformed/deformed11B1.csv",
        "force/force11B1.csv",
        "original/original11B1.csv",
        "tracked/tracked11B1.csv",
        "weights/weights11B1.csv",
    }
    assert meta["source"] == "iact-corl2017" and "CoRL 2017" in meta["citation"]
    assert json.loads(attachment.data)["session_id"] == sid


@pytest.mark.parametrize("sid", ["corl2017-p00-table-B2", "corl2017-p02-table-B2"])
def test_replaying_the_study_learner_reproduces_the_study_robot(
    corl_full: ImportResult, sid: str
) -> None:
    """`map` with the study's deformation step (μ = 0.01) replayed on a table session of
    condition B ends where the study's robot ended online (logged weights: 0.947, 0.890) —
    which needs the angles, the time axis and the torque sign (applied = −sensed) right."""
    import dataclasses

    from phri_data.datasets.reader import open_dataset
    from phri_data.learners.context import build_learner_context
    from phri_data.learners.map_update import MapLearner
    from phri_data.tasks import TASKS

    row = next(r for r in corl_full.rows if r["session_id"] == sid)
    context = build_learner_context(TASKS.get("table"), ArmKinematics())
    obs = logged_samples(open_dataset(corl_full.out_dir).steps(sid))
    finals = []
    for sign in (1.0, -1.0):
        learner = MapLearner(mu=0.01)
        learner.reset(context, np.random.default_rng(0))
        for o in obs:
            learner.observe(dataclasses.replace(o, tau_human_Nm=sign * o.tau_human_Nm))
        assert learner.theta_ is not None
        finals.append(float(learner.theta_[1]))
    study = row["theta_final"][1]
    assert 0.85 < study < 0.95
    assert abs(finals[0] - study) < 0.03  # as imported
    assert abs(finals[1] - study) > 0.5  # with the logged (sensed) sign it learns otherwise
