"""The `mcts` learner on the `tabletop` task: the learner contract, advice, learning over
episodes (on an ideal arm that is exactly where the plan says, and on the simulated arm)."""

from __future__ import annotations

import dataclasses
import functools
import json

import numpy as np
import pytest

from phri_data import testing
from phri_data.errors import ConfigError, LearnerError
from phri_data.learners import LEARNER_SUMMARIES, LEARNERS, LearnerContext, Observation
from phri_data.learners.context import build_learner_context
from phri_data.learners.factory import learner_settings, make_learner
from phri_data.learners.options import MCTSLearner
from phri_data.planning.interpolation import WaypointInterpolator
from phri_data.planning.options import OptionPlanner, TabletopModel, best_sequence
from phri_data.recorders.config import SessionConfig
from phri_data.recorders.session import run_session
from phri_data.recorders.summary import session_summary
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS
from phri_data.tasks.tabletop import TABLETOP

KIN = ArmKinematics()
CONTEXT = build_learner_context(TABLETOP, KIN)
OPTIMUM = best_sequence(TabletopModel(OptionPlanner(TABLETOP, KIN), TABLETOP.theta_star))[0]


def _episode(learner: MCTSLearner, episode: int, seed: int) -> dict[str, object]:
    """One episode on an ideal arm: every 0.1 s sample is at the plan's joint angles."""
    learner.reset(dataclasses.replace(CONTEXT, episode=episode), np.random.default_rng(seed))
    spline = None
    for k in range(1, round(TABLETOP.duration_s / 0.1) + 1):
        t = k * 0.1
        plan = learner.plan()
        if spline is None or spline.t_s[-1] != plan.t_s[-1]:
            spline = WaypointInterpolator(plan.waypoints_rad, plan.t_s)
        q = spline(t)[0][0]
        learner.observe(
            Observation(t, q, np.zeros(7), np.zeros(7), False, KIN.ee_position(q), np.zeros(6))
        )
    return learner.history_[-1]


@pytest.mark.parametrize(
    "factory",
    [MCTSLearner, functools.partial(MCTSLearner, feedback_probability=1.0)],
    ids=["alone", "advised"],
)
def test_mcts_keeps_the_learner_contract_on_tabletop(factory: type[MCTSLearner]) -> None:
    testing.check_learner(factory, "tabletop", name="mcts")


def test_registered_with_a_summary_and_its_settings() -> None:
    assert LEARNERS.get("mcts") is MCTSLearner
    assert "UCB1" in LEARNER_SUMMARIES["mcts"]
    assert learner_settings("mcts") == (
        "advice_accuracy",
        "advice_latency_s",
        "exploration",
        "feedback_probability",
    )
    assert not MCTSLearner().applies_to("objective")
    assert MCTSLearner().applies_to("sequential")


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("feedback_probability", "1.5", r"feedback_probability must be in \[0, 1\], got 1.5"),
        ("advice_accuracy", "-0.1", r"advice_accuracy must be in \[0, 1\], got -0.1"),
        ("advice_latency_s", "99", r"advice_latency_s must be in \[0, 60\] s, got 99"),
        ("exploration", "nan", "exploration must be finite, got nan"),
    ],
)
def test_bad_settings_are_one_line_errors_naming_the_value(
    key: str, value: str, message: str
) -> None:
    with pytest.raises(LearnerError, match=message):
        make_learner("mcts", {key: value})
    with pytest.raises(ConfigError, match="does not take"):
        make_learner("mcts", {"budget": "3"})


def test_reset_refuses_other_tasks() -> None:
    context = build_learner_context(TASKS.get("cup"), KIN)
    with pytest.raises(LearnerError, match="sequential tasks only, got objective task 'cup'"):
        MCTSLearner().reset(context, np.random.default_rng(0))


def test_a_right_adviser_always_heeded_gives_the_optimum_in_the_first_episode() -> None:
    learner = MCTSLearner(feedback_probability=1.0, advice_accuracy=1.0)
    first = _episode(learner, 0, 0)
    assert tuple(first["options"]) == OPTIMUM  # type: ignore[arg-type]
    assert first["success"] and first["choices"] == ["advice"] * 6
    assert learner.learnt_sequence() == OPTIMUM
    records = learner.pop_advice(TABLETOP.duration_s)
    assert [r.decision for r in records] == list(range(6))
    assert all(r.correct and r.taken and not r.late and r.chosen == r.option for r in records)
    assert [r.t_ns for r in records] == [round((4 * k + 0.5) * 1e9) for k in range(6)]
    assert [r.arrived_t_ns for r in records] == [round((4 * k + 0.3) * 1e9) for k in range(6)]
    assert learner.pop_advice(TABLETOP.duration_s) == []  # each record once


def test_late_advice_is_logged_and_never_taken() -> None:
    learner = MCTSLearner(feedback_probability=1.0, advice_accuracy=1.0, advice_latency_s=0.8)
    history = _episode(learner, 0, 1)
    assert "advice" not in history["choices"]  # type: ignore[operator]
    records = learner.pop_advice(TABLETOP.duration_s)
    assert records and all(r.late and not r.taken for r in records)
    assert all(r.t_ns == r.arrived_t_ns for r in records)


def _episodes_to_success(learner: MCTSLearner, seed: int, most: int) -> int:
    """The first episode (0, 1, …) of a campaign that succeeds; `most` when none does."""
    for e in range(most):
        if _episode(learner, e, 1000 * seed + e)["success"]:
            return e
    return most


def test_without_advice_mcts_learns_to_clear_the_table_over_episodes() -> None:
    """14 sequences, 2 of them successful: each of 3 campaigns succeeds within 80 episodes
    (on the task model, 300 seeds of `search` first succeed after at most 46 iterations; these
    three after 12, 31 and 43), and its tree holds every episode."""
    for seed in range(3):
        learner = MCTSLearner()
        first = _episodes_to_success(learner, seed, 80)
        assert first < 80
        assert learner.tree_ is not None and learner.tree_.iterations == first + 1
        assert learner.history_[-1]["success"] and learner.state_dict()["first_success_episode"]


def test_advice_speeds_learning_up() -> None:
    """Right nine times in ten, taken half the time: summed over 6 campaigns the first success
    comes at least twice as soon as alone (measured: after 27 episodes against 138, one campaign
    alone not succeeding within 40)."""
    totals = {
        p: sum(_episodes_to_success(MCTSLearner(feedback_probability=p), s, 40) for s in range(6))
        for p in (0.0, 0.5)
    }
    assert totals[0.5] * 2 < totals[0.0]


def test_episode_zero_forgets_and_later_episodes_keep_the_tree() -> None:
    learner = MCTSLearner()
    _episode(learner, 0, 0)
    _episode(learner, 1, 1)
    assert learner.tree_ is not None and learner.tree_.iterations == 2
    _episode(learner, 0, 2)
    assert learner.tree_.iterations == 1 and len(learner.history_) == 1
    state = learner.state_dict()
    assert json.loads(json.dumps(state, allow_nan=False)) == state
    assert state["tree"]["iterations"] == 1 and state["episodes_done"] == 1


def test_a_short_session_is_backed_up_at_the_next_reset() -> None:
    learner = MCTSLearner()
    context: LearnerContext = dataclasses.replace(CONTEXT, episode=0)
    learner.reset(context, np.random.default_rng(0))
    q = np.asarray(TABLETOP.start_q_rad)
    for k in range(1, 11):
        learner.observe(
            Observation(k * 0.1, q, np.zeros(7), np.zeros(7), False, np.zeros(3), np.zeros(6))
        )
    assert learner.history_ == []
    learner.reset(dataclasses.replace(context, episode=1), np.random.default_rng(1))
    assert len(learner.history_) == 1 and learner.tree_ is not None
    assert learner.tree_.iterations == 1


def test_on_the_simulated_arm_advice_gives_success_and_the_return_is_the_sessions() -> None:
    """A session on the impedance arm with a right adviser always heeded: the table is cleared
    (task_cost 0 within the 3 cm tolerance), the learner's return is the sessions row's
    episode_return, and the person never pushed (hands off)."""
    cfg = SessionConfig(
        session_id="tabletop-advised",
        index=0,
        task="tabletop",
        learner="mcts",
        human="rational",
        seed=0,
        learner_params=(("feedback_probability", "1"), ("advice_accuracy", "1")),
    )
    run = run_session(cfg, None)
    assert run.trace is not None
    row = session_summary(run.setup, run.trace, run.steps, run.q_final)
    learner = run.setup.learner
    assert isinstance(learner, MCTSLearner)
    history = learner.history_[-1]
    assert history["success"] and tuple(history["options"]) == OPTIMUM  # type: ignore[arg-type]
    assert row["episode_return"] == pytest.approx(history["return"], abs=1e-9)
    assert row["task_cost"] <= TABLETOP.tolerance_m
    assert -4.5 < row["episode_return"] < -3.455  # the planned optimum's path, plus tracking
    assert row["effort_force_Ns"] == 0.0 and row["n_corrections"] == 0
