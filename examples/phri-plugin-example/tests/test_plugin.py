"""The plug-in's own tests: phri-data's contract checks, then what `mine` and `steady` add."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from phri_plugin_example import AnnealedMapLearner, steady_human

from phri_data.errors import LearnerError
from phri_data.humans import HUMANS, RationalHuman
from phri_data.learners.context import build_learner_context
from phri_data.learners.map_update import MapLearner
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS
from phri_data.testing import check_human_model, check_learner, noisy_stream, rollout


@pytest.mark.parametrize("task", ["cup", "table", "laptop"])
def test_mine_keeps_the_learner_contract(task: str) -> None:
    check_learner(AnnealedMapLearner, task, name="mine")


def test_mine_keeps_the_contract_under_the_study_profile() -> None:
    check_learner(functools.partial(AnnealedMapLearner, decay=0.5), "cup", profile="corl2017")


def test_steady_keeps_the_human_contract() -> None:
    check_human_model(steady_human, name="steady")


def _weights(learner: AnnealedMapLearner | MapLearner, task: str) -> np.ndarray:
    """θ̂ after each of 60 noisy samples (60, F)."""
    learner.reset(build_learner_context(TASKS.get(task), ArmKinematics()), np.random.default_rng(0))
    out = []
    for obs in noisy_stream(task, 4, n=60, scale_Nm=10.0):
        learner.observe(obs)
        assert learner.theta_ is not None
        out.append(learner.theta_.copy())
    return np.array(out)


def test_no_decay_is_map_and_decay_takes_smaller_steps() -> None:
    mapped = _weights(MapLearner(), "table")
    np.testing.assert_array_equal(_weights(AnnealedMapLearner(decay=0.0), "table"), mapped)
    annealed = _weights(AnnealedMapLearner(decay=1.0), "table")
    assert np.abs(np.diff(mapped[:, 1])).sum() > 0.0, "the stream must move map's weight"
    assert np.abs(np.diff(annealed[:, 1])).sum() < np.abs(np.diff(mapped[:, 1])).sum()


def test_a_later_episode_goes_on_from_what_the_last_one_learnt() -> None:
    learner = AnnealedMapLearner()
    context = build_learner_context(TASKS.get("table"), ArmKinematics())
    learner.reset(context, np.random.default_rng(0))
    for obs in noisy_stream("table", 4, n=60, scale_Nm=10.0):  # moves θ̂ (see below)
        learner.observe(obs)
    learnt, updates = np.array(learner.theta_), learner.n_updates_
    assert updates > 0 and not np.array_equal(learnt, context.theta0)
    learner.reset(dataclasses.replace(context, episode=1), np.random.default_rng(1))
    np.testing.assert_array_equal(learner.theta_, learnt)
    assert learner.n_updates_ == updates and learner.plan_version_ == 1
    learner.reset(context, np.random.default_rng(0))  # episode 0: a new campaign
    np.testing.assert_array_equal(learner.theta_, context.theta0)
    assert learner.n_updates_ == 0


@pytest.mark.parametrize("decay", [-0.1, float("nan"), 11.0, "fast", True])
def test_a_bad_decay_is_a_one_line_error(decay: object) -> None:
    with pytest.raises(LearnerError, match="mine: decay must"):
        AnnealedMapLearner(decay=decay)  # type: ignore[arg-type]


def test_steady_does_not_tire_and_holds_on() -> None:
    """A robot that stays 8 cm off: `rational` tires from push to push, `steady` does not, and
    within one push `steady`'s force grows while `rational`'s stays that of its spring."""
    offset = np.array([0.0, 0.08, 0.0])
    quiet = {"force_noise_N": 0.0, "torque_noise_Nm": 0.0}
    rational = HUMANS.get("rational")(**quiet)
    steady = steady_human(**quiet)
    pushes = {}
    for human in (rational, steady):
        assert isinstance(human, RationalHuman)
        force = np.linalg.norm(rollout(human, 0, offset, 60)[:, :3], axis=1)
        gains = [c["fatigue_gain"] for c in human.corrections_]
        assert len(gains) >= 2, human.name
        pushes[human.name] = (gains, force[np.flatnonzero(force)[0] + np.array([100, 1000])])
    assert np.all(np.diff(pushes["rational"][0]) < 0) and set(pushes["steady"][0]) == {1.0}
    rational_start, rational_later = pushes["rational"][1]
    steady_start, steady_later = pushes["steady"][1]
    assert rational_later == pytest.approx(rational_start, rel=0.2)
    assert steady_later > 1.3 * steady_start
