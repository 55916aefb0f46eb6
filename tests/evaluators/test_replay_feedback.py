"""Replay hands a FeedbackLearner the session's comparisons, demonstrations and e-stops in time
order with the interaction samples; other learners get the samples only."""

from __future__ import annotations

from pathlib import Path

import duckdb
import numpy as np

from phri_data.evaluators.replay import replay_learner
from phri_data.learners.base import FeedbackLearner, Observation
from phri_data.learners.baseline import NoLearning
from phri_data.learners.context import build_learner_context
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.feedback import ComparisonRecord, EStopRecord, Feedback
from phri_data.tasks import TASKS


class _Listener(NoLearning):
    """Logs what it is given; each feedback record doubles θ̂ (so the history shows it)."""

    name = "listener"

    def __init__(self) -> None:
        super().__init__()
        self.seen: list[str] = []

    def observe(self, obs: Observation) -> None:
        self.seen.append(f"sample {obs.t_s:.1f}")

    def observe_feedback(self, feedback: Feedback) -> None:
        self.seen.append(f"{type(feedback).__name__} {feedback.index}")
        assert self.theta_ is not None
        self.theta_ = 2.0 * self.theta_

    def propose_comparison(
        self, t_s: float, rng: np.random.Generator
    ) -> tuple[Trajectory, Trajectory, str]:
        plan = self.plan()
        return plan, plan, "random"


def _sample(t_s: float) -> Observation:
    zeros = np.zeros(7)
    return Observation(t_s, zeros, zeros, zeros, False, np.zeros(3), np.zeros(6))


def _comparison(index: int, t_ns: int, response_ns: int) -> ComparisonRecord:
    path = np.zeros((2, 7))
    times = np.array([0, 10**9], dtype=np.int64)
    ee, phi = np.zeros((2, 3)), np.zeros(2)
    return ComparisonRecord(
        index, t_ns, response_ns, "random", 0, path, times, ee, phi, path, times, ee, phi
    )


def test_records_arrive_in_time_order_and_only_for_a_feedback_learner() -> None:
    context = build_learner_context(TASKS.get("cup"), ArmKinematics())
    samples = [_sample(0.1 * k) for k in range(1, 4)]
    estop = EStopRecord(0, 200_000_000, "keep-out", np.zeros(7), np.zeros(3))
    late = _comparison(0, 250_000_000, 10**9)  # answered at 1.25 s, after the last sample
    early = _comparison(1, 50_000_000, 50_000_000)  # answered at 0.1 s: before that sample
    listener = _Listener()
    assert isinstance(listener, FeedbackLearner)
    rng = np.random.default_rng(0)
    feedback = [estop, late, early]
    run = replay_learner(listener, context, samples, context.theta0, rng, None, feedback)
    assert listener.seen == [
        "ComparisonRecord 1",
        "sample 0.1",
        "EStopRecord 0",
        "sample 0.2",
        "sample 0.3",
        "ComparisonRecord 0",
    ]
    np.testing.assert_allclose(run.t_s, [0.0, 0.1, 0.1, 0.2, 0.2, 0.3, 1.25])
    assert run.theta is not None
    np.testing.assert_allclose(run.theta[-1], 8.0 * context.theta0)

    baseline = NoLearning()
    plain = replay_learner(baseline, context, samples, context.theta0, rng, None, [estop, late])
    assert not isinstance(baseline, FeedbackLearner)
    np.testing.assert_allclose(plain.t_s, [0.0, 0.1, 0.2, 0.3])


def test_phri_evaluate_replays_a_recorded_sessions_comparisons(tmp_path: Path) -> None:
    """rrc replayed on its own sessions (corrections, then 3 comparisons after the task) gets
    the 3 answers after the last sample and ends near the θ̂ it reached online; map ignores
    them."""
    from phri_data import api

    protocol = "corrections+comparisons:3"
    config = api.record_config("cup", learner="rrc", sessions=2, seed=0, protocol=protocol)
    api.record(config, tmp_path / "ds")
    api.evaluate(tmp_path / "ds", "rrc,map", out=tmp_path / "eval", mode="replay")
    with duckdb.connect() as con:
        sessions = con.execute(
            "SELECT session_id, theta_final, duration_s FROM read_parquet(?)",
            [str(tmp_path / "ds" / "tables" / "sessions.parquet")],
        ).fetchall()
        thetas = con.execute(
            "SELECT session_id, learner, t_s, theta FROM read_parquet(?) ORDER BY t_s",
            [str(tmp_path / "eval" / "thetas.parquet")],
        ).fetchall()
    for sid, online_final, duration_s in sessions:
        rrc = [(t, th) for s, learner, t, th in thetas if s == sid and learner == "rrc"]
        map_ = [(t, th) for s, learner, t, th in thetas if s == sid and learner == "map"]
        assert len(rrc) == len(map_) + 3
        assert all(t > duration_s for t, _ in rrc[-3:])
        assert all(t <= duration_s for t, _ in map_)
        np.testing.assert_allclose(rrc[-1][1], online_final, atol=0.05)
