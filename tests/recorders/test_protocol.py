"""Session protocols: parsing, configs, comparisons after the task, the keep-out e-stop and the
hold, byte identity of the default protocol."""

from __future__ import annotations

import dataclasses
import itertools
import json
import math
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from phri_data.errors import ConfigError
from phri_data.learners.base import FeedbackLearner, LearnerContext
from phri_data.learners.baseline import NoLearning
from phri_data.planning.trajectory import Trajectory
from phri_data.recorders.config import RecordConfig, SessionConfig, session_config_from_dict
from phri_data.recorders.protocol import ProtocolSpec, parse_protocol
from phri_data.recorders.session import run_session
from phri_data.schema.feedback import ComparisonRecord, EStopRecord, Feedback
from phri_data.tasks.zones import keepout_zone
from tests.e2e.helpers import run_cli


def _config(task: str, protocol: str, duration_s: float, learner: str = "none") -> SessionConfig:
    record = RecordConfig(
        task=task, learner=learner, human="rational", duration_s=duration_s, protocol=protocol
    )
    return record.session_configs()[0]


@pytest.mark.parametrize(
    ("text", "spec", "canonical"),
    [
        ("corrections", ProtocolSpec(), "corrections"),
        ("corrections+comparisons:3", ProtocolSpec(comparisons=3), "corrections+comparisons:3"),
        ("comparisons:3+corrections", ProtocolSpec(comparisons=3), "corrections+comparisons:3"),
        ("comparisons:5", ProtocolSpec(corrections=False, comparisons=5), "comparisons:5"),
        ("comparisons", ProtocolSpec(corrections=False, comparisons=1), "comparisons:1"),
        ("corrections+estop", ProtocolSpec(estop="keep-out"), "corrections+estop"),
        ("estop:keep-out", ProtocolSpec(corrections=False, estop="keep-out"), "estop"),
        ("estop:boltzmann", ProtocolSpec(corrections=False, estop="boltzmann"), "estop:boltzmann"),
        (
            "demonstration",
            ProtocolSpec(corrections=False, demonstration_s=math.inf),
            "demonstration",
        ),
        (
            "demonstration:5+corrections",
            ProtocolSpec(demonstration_s=5.0),
            "corrections+demonstration:5",
        ),
    ],
)
def test_good_specs_parse_to_their_canonical_name(
    text: str, spec: ProtocolSpec, canonical: str
) -> None:
    parsed = parse_protocol(text)
    assert parsed == spec
    assert parsed.name == canonical
    assert parse_protocol(canonical) == parsed


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("", "unknown part ''"),
        ("correction", "unknown part 'correction'"),
        ("comparisons:0", "count 1 to 100"),
        ("comparisons:x", "count 1 to 100"),
        ("comparisons:101", "count 1 to 100"),
        ("corrections+corrections", "'corrections' appears twice"),
        ("estop:sometimes", "unknown part 'estop:sometimes'"),
        ("corrections:2", "unknown part 'corrections:2'"),
        ("demonstration:-1", "segment length in seconds > 0"),
        ("demonstration:inf", "segment length in seconds > 0"),
    ],
)
def test_bad_specs_name_the_flag_and_value(text: str, message: str) -> None:
    with pytest.raises(ConfigError, match=f"^--protocol {re.escape(repr(text))}: .*{message}"):
        parse_protocol(text)


def test_configs_keep_their_bytes_by_default_and_round_trip_otherwise() -> None:
    default = RecordConfig(task="cup", learner="map", human="rational").session_configs()[0]
    assert "protocol" not in default.to_dict() and "teacher_params" not in default.to_dict()
    explicit = RecordConfig(
        task="cup", learner="map", human="rational", protocol="corrections"
    ).session_configs()[0]
    assert explicit.to_dict() == default.to_dict()
    feedback = RecordConfig(
        task="cup",
        learner="map",
        human="rational",
        protocol="comparisons:2+corrections",
        teacher_params={"beta_comparison": 2.0},
    ).session_configs()[0]
    data = json.loads(json.dumps(feedback.to_dict()))
    assert data["protocol"] == "corrections+comparisons:2"
    assert data["teacher_params"] == {"beta_comparison": 2.0}
    assert session_config_from_dict(data) == feedback


def test_protocols_the_task_cannot_run_are_config_errors() -> None:
    with pytest.raises(ConfigError, match=r"needs an objective task.*'transport'"):
        RecordConfig(
            task="transport", learner="none", human="rational", protocol="estop"
        ).session_configs()
    with pytest.raises(ConfigError, match=r"whole 0.5 s waypoint intervals .* at most 2 s"):
        RecordConfig(
            task="cup", learner="none", human="r", duration_s=2.0, protocol="demonstration:2.5"
        ).session_configs()
    with pytest.raises(ConfigError, match=r"--teacher-param: .*no comparison"):
        RecordConfig(task="cup", learner="none", human="r", teacher_params={"beta_estop": 1.0})
    with pytest.raises(ConfigError, match="unknown teacher parameter"):
        RecordConfig(
            task="cup", learner="none", human="r", protocol="estop", teacher_params={"x": 1.0}
        )


class ListeningLearner(NoLearning):
    """`none` that also proposes comparisons (its plan against θ0 + 1 on the task weight) and
    counts the feedback it is handed."""

    name = "listening"

    def __init__(self) -> None:
        super().__init__()
        self.heard: list[Feedback] = []
        self.proposed_at: list[float] = []
        self._other: Trajectory | None = None

    def reset(self, context: LearnerContext, rng: np.random.Generator) -> None:
        super().reset(context, rng)
        theta = np.array(context.theta0, dtype=np.float64)
        theta[-1] += 1.0
        self._other = context.plan(theta, None, 0.0)

    def observe_feedback(self, feedback: Feedback) -> None:
        self.heard.append(feedback)
        self.plan_version_ += 1  # as a learner that replans on every answer

    def propose_comparison(
        self, t_s: float, rng: np.random.Generator
    ) -> tuple[Trajectory, Trajectory, str]:
        assert self._other is not None
        self.proposed_at.append(t_s)
        return self.plan(), self._other, "active"

    def state_dict(self) -> dict[str, Any]:
        return {"name": self.name}


def test_comparisons_follow_the_task_each_after_the_previous_answer() -> None:
    learner = ListeningLearner()
    assert isinstance(learner, FeedbackLearner)
    config = _config("cup", "corrections+comparisons:3", 1.0)
    run = run_session(config, None, learner=learner)
    comparisons = [r for r in run.feedback if isinstance(r, ComparisonRecord)]
    assert len(comparisons) == 3 == len(run.feedback)
    assert comparisons[0].t_ns == 1_000_000_000  # the task's end
    for before, after in itertools.pairwise(comparisons):
        assert after.t_ns == before.t_ns + before.response_time_ns
    assert all(r.query == "active" and r.response_time_ns > 0 for r in comparisons)
    assert [r.index for r in comparisons] == [0, 1, 2]
    assert learner.heard == run.feedback
    assert learner.proposed_at == [r.t_ns / 1e9 for r in comparisons]
    first = comparisons[0]
    assert first.ee_path_a_world_m.shape == (first.waypoints_a_rad.shape[0], 3)
    # Φ in cost form, of the shown paths: A is the θ0 plan (more cup tilt than θ0 + 1's)
    assert first.phi_a[1] > first.phi_b[1] + 1.0
    # each answer replanned: θ̂ / plan logged at the answer's time, after the task's end
    assert run.trace is not None
    later = [p.t_ns for p in run.trace.plans if p.t_ns >= 1_000_000_000]
    assert later == [r.t_ns + r.response_time_ns for r in comparisons]


def test_comparisons_without_a_feedback_learner_are_random_pairs_and_hands_off() -> None:
    run = run_session(_config("table", "comparisons:2", 1.0, learner="map"), None)
    assert [type(r) for r in run.feedback] == [ComparisonRecord, ComparisonRecord]
    assert all(isinstance(r, ComparisonRecord) and r.query == "random" for r in run.feedback)
    assert not np.any(run.steps[0].wrench_ee_N)  # no corrections: the person does not push
    again = run_session(_config("table", "comparisons:2", 1.0, learner="map"), None)
    assert [r.chosen for r in again.feedback] == [r.chosen for r in run.feedback]  # type: ignore[union-attr]


def test_keepout_estop_stops_in_the_zone_and_the_robot_holds() -> None:
    run = run_session(_config("laptop", "estop", 12.0), None)
    stops = [r for r in run.feedback if isinstance(r, EStopRecord)]
    assert len(stops) == 1 and stops[0].reason == "keep-out"
    stop = stops[0]
    zone = keepout_zone("laptop")
    assert zone is not None and bool(zone.contains(stop.ee_pos_world_m))
    steps = run.steps[0]
    assert 2e9 < stop.t_ns < 11e9  # the θ0 plan enters at about 7 s
    settled = steps.t_ns >= stop.t_ns + 1_000_000_000
    assert settled.sum() > 500
    assert np.abs(steps.qd_rad_s[settled]).max() < 0.02  # rad/s: at rest (≈ 1e-3)
    assert np.abs(steps.q_rad[settled] - stop.q_rad).max() < 0.01  # rad: where it stopped
    assert not np.any(steps.wrench_ee_N[steps.t_ns > stop.t_ns])  # the person let go


def test_default_protocol_records_byte_identical_mcaps(tmp_path: Path) -> None:
    before = RecordConfig(task="cup", learner="map", human="rational", duration_s=1.0)
    config = before.session_configs()[0]
    explicit = dataclasses.replace(config, protocol="corrections")
    a = run_session(config, tmp_path / "a.mcap")
    b = run_session(explicit, tmp_path / "b.mcap")
    assert (tmp_path / "a.mcap").read_bytes() == (tmp_path / "b.mcap").read_bytes()
    assert a.mcap_sha256 == b.mcap_sha256 and a.feedback == [] == b.feedback


def test_cli_rejects_a_bad_protocol_in_one_line(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    out = str(tmp_path / "run")
    result = run_cli(capsys, "record", "--task", "cup", "--protocol", "comparisons:0", "--out", out)
    assert result.code == 2
    assert result.err.strip().count("\n") == 0
    assert "--protocol 'comparisons:0'" in result.err
    assert not (tmp_path / "run").exists()


def test_boltzmann_estop_stops_at_a_plan_waypoint_time_and_holds() -> None:
    # the θ0 plan crosses the laptop (θ*ᵀΦ ≈ 100 against a few cost units for stopping
    # before it): "no stop" has a probability below e^-50
    run = run_session(_config("laptop", "estop:boltzmann", 15.0), None)
    stops = [r for r in run.feedback if isinstance(r, EStopRecord)]
    assert len(stops) == 1
    stop = stops[0]
    assert stop.reason == "boltzmann" and stop.t_ns % 500_000_000 == 0  # a waypoint time
    steps = run.steps[0]
    settled = steps.t_ns >= stop.t_ns + 1_000_000_000
    assert settled.sum() > 500
    assert np.abs(steps.qd_rad_s[settled]).max() < 0.02


@pytest.mark.parametrize("task", ["cup", "laptop"])
def test_the_boltzmann_stop_is_not_at_the_first_waypoint_almost_surely(task: str) -> None:
    # with the literal "stay" (no price for the task left undone) the cup stop was at the
    # first waypoint with P ≈ 0.93; now 0.24 (cup) and 0.08 (laptop, where the stop is
    # spread over the waypoints before the path enters the feature's disc at 5.5 s)
    from phri_data.humans.stopping import stop_choices
    from phri_data.recorders.setup import build_session

    s = build_session(_config(task, "estop:boltzmann", 15.0))
    plan = s.learner.plan()
    choices = stop_choices(s.context.features, plan.t_s, plan.t_s, plan.waypoints_rad, 0.0)
    own = s.context.plan(s.teacher.theta_star, None, 0.0)
    p = s.teacher.stop_probabilities(choices, s.context.features(own.waypoints_rad))
    assert p[0] < 0.4 and p[-1] < 0.01  # "no stop" is the last choice
    if task == "laptop":
        assert p[choices.times_s <= 6.0].sum() > 0.95


@pytest.mark.parametrize(("task", "at_least"), [("cup", 0.15), ("laptop", 1.5)])
def test_a_keep_out_stop_raises_the_protected_weight(task: str, at_least: float) -> None:
    # from θ0 (weight 0), one stop and no corrections: cup 0.25 of θ_max 1, laptop 3.1 of 10
    # (the literal "up to t, then stay" left both at exactly 0)
    run = run_session(_config(task, "estop", 15.0, learner="rrc"), None)
    assert run.trace is not None and [type(r) for r in run.feedback] == [EStopRecord]
    assert run.trace.theta[0][1] == 0.0 and run.trace.theta[-1][1] > at_least


def test_closed_loop_evaluation_runs_the_sessions_protocol() -> None:
    from phri_data.evaluators.closed_loop import closed_loop_learner

    config = _config("laptop", "corrections", 12.0)
    free, _ = closed_loop_learner(config, "none")
    stopped, _ = closed_loop_learner(dataclasses.replace(config, protocol="estop"), "none")
    assert closed_loop_learner(config, "none")[0].metrics == free.metrics
    # held in the zone: the executed path is shorter (less efficiency cost) than the free one
    assert stopped.metrics["efficiency_cost"] < 0.8 * free.metrics["efficiency_cost"]


def test_protocols_of_one_learner_share_a_dataset(tmp_path: Path) -> None:
    import pyarrow.parquet as pq

    from phri_data.api import record

    plans = [
        RecordConfig(task="cup", learner="none", human="rational", duration_s=1.0, protocol=p)
        for p in ("corrections", "comparisons:2")
    ]
    result = record(plans, tmp_path / "ds")
    assert result.session_ids == [
        "cup-none-rational-s0-0000",  # the default protocol keeps its id
        "cup-none-comparisons2-rational-s0-0000",
    ]
    table = pq.read_table(tmp_path / "ds" / "tables" / "comparisons.parquet")
    assert table.column("session_id").to_pylist() == [result.session_ids[1]] * 2


def test_the_cup_is_stopped_when_it_tilts_past_spilling_and_not_on_the_optimal_path() -> None:
    from phri_data.planning.interpolation import WaypointInterpolator
    from phri_data.tasks.zones import TiltZone

    run = run_session(_config("cup", "estop", 6.0), None)
    zone = keepout_zone("cup")
    assert isinstance(zone, TiltZone)
    kin = run.setup.kinematics
    (stop,) = run.feedback
    assert isinstance(stop, EStopRecord) and stop.reason == "keep-out"
    assert zone.tilt_rad(kin.ee_pose(stop.q_rad)[1]) > zone.max_tilt_rad  # θ0 plan: up to 54°
    optimal = run.setup.optimal
    t = np.arange(0.0, optimal.t_s[-1], 0.05)
    q, _ = WaypointInterpolator(optimal.waypoints_rad, optimal.t_s)(t)
    tilts = [zone.tilt_rad(rot) for rot in kin.ee_poses(q)[1]]
    assert max(tilts) < zone.max_tilt_rad - np.deg2rad(5.0)  # θ*'s plan: at most ≈ 9°


def test_estop_modes_are_the_record_reasons() -> None:
    from phri_data.recorders.protocol_spec import ESTOP_MODES
    from phri_data.schema.feedback import ESTOP_REASONS

    assert ESTOP_MODES == ESTOP_REASONS
