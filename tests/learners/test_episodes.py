"""Learning over episodes: `reset` with ``context.episode > 0`` keeps what a learner learnt
(θ̂, belief, Q function, PoWER's motion policy), with episode 0 it forgets."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from phri_data.learners import LEARNERS
from phri_data.learners.context import build_learner_context
from phri_data.learners.rl import GPQLearner, HierarchicalLearner
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS
from phri_data.testing import noisy_stream

KIN = ArmKinematics()


def _context(task: str, episode: int = 0):  # type: ignore[no-untyped-def]
    context = build_learner_context(TASKS.get(task), KIN, "dense")
    return dataclasses.replace(context, episode=episode)


def _feed(learner, stream) -> None:  # type: ignore[no-untyped-def]
    for obs in stream:
        learner.observe(obs)
        learner.plan()
        learner.act(obs)


@pytest.mark.parametrize("name", ["map", "map-onefeat", "qmdp"])
def test_objective_learners_start_a_later_episode_from_what_they_learnt(name: str) -> None:
    learner = LEARNERS.get(name)()
    learner.reset(_context("cup"), np.random.default_rng(0))
    theta0 = learner.theta_.copy()
    _feed(learner, noisy_stream("cup", seed=3, n=20, scale_Nm=12.0))
    learnt = learner.theta_.copy()
    assert not np.allclose(learnt, theta0), "the stream must teach the learner something"
    learner.reset(_context("cup", episode=1), np.random.default_rng(1))
    np.testing.assert_array_equal(learner.theta_, learnt)
    first_plan = learner.plan().waypoints_rad
    fresh = LEARNERS.get(name)()
    fresh.reset(_context("cup"), np.random.default_rng(1))
    assert not np.allclose(first_plan, fresh.plan().waypoints_rad), "plans from θ̂, not θ0"
    learner.reset(_context("cup", episode=0), np.random.default_rng(1))
    np.testing.assert_array_equal(learner.theta_, theta0)


def test_gp_q_keeps_its_q_function_and_anneals_the_human_weight() -> None:
    learner = GPQLearner(human_weight_decay="0.5")
    learner.reset(_context("reach"), np.random.default_rng(0))
    beta = learner.settings.beta
    _feed(learner, noisy_stream("reach", seed=1, n=30))
    agent = learner.agent_
    assert agent is not None
    basis = agent.gp.state_dict()
    steps = agent.n_steps_
    assert steps > 0
    learner.reset(_context("reach", episode=2), np.random.default_rng(1))
    assert learner.agent_ is agent and agent.n_steps_ == steps
    assert agent.gp.state_dict() == basis, "the Q function carries over unchanged"
    assert learner.settings.beta == pytest.approx(beta * 0.25)
    np.testing.assert_allclose(learner.theta_, [1.0, beta * 0.25])
    assert learner.episode_return_ == 0.0
    learner.reset(_context("reach", episode=0), np.random.default_rng(1))
    assert learner.agent_ is not agent and learner.agent_.n_steps_ == 0
    assert learner.settings.beta == pytest.approx(beta)


def test_hierarchical_runs_power_rollouts_then_the_low_level() -> None:
    kw = {"n_iterations": "2", "rollouts_per_iteration": "4", "high_level_episodes": "2"}
    learner = HierarchicalLearner(**kw)
    learner.reset(_context("reach"), np.random.default_rng(0))
    assert learner.high_level_ and learner.mean_weights_ is not None
    model_policy = learner.mean_weights_.copy()
    explored = learner.weights_.copy()
    assert not np.allclose(explored, model_policy), "a rollout explores around θ"
    _feed(learner, noisy_stream("reach", seed=1, n=30))
    assert learner.agent_ is not None and learner.agent_.n_steps_ == 0, "low level off"
    assert learner.episode_return_ < 0.0
    learner.reset(_context("reach", episode=1), np.random.default_rng(1))
    assert learner.high_level_
    # one rollout in PoWER's memory: θ moves all the way to it
    np.testing.assert_allclose(learner.mean_weights_, explored)
    _feed(learner, noisy_stream("reach", seed=2, n=30))
    learner.reset(_context("reach", episode=2), np.random.default_rng(2))
    assert not learner.high_level_
    np.testing.assert_array_equal(learner.weights_, learner.mean_weights_)
    _feed(learner, noisy_stream("reach", seed=3, n=30))
    assert learner.agent_ is not None and learner.agent_.n_steps_ > 0, "low level on"
    state = learner.state_dict()["power"]
    assert state["episode_rollouts"] == 2 and state["high_level"] is False
