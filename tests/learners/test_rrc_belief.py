"""`rrc`'s grid belief: qmdp's support and prior, Bayes updates, mean, entropy."""

from __future__ import annotations

import numpy as np
import pytest

from phri_data.errors import LearnerError
from phri_data.learners.base import LearnerContext
from phri_data.learners.context import build_learner_context
from phri_data.learners.qmdp import QmdpLearner
from phri_data.learners.rrc.belief import GridBelief, grid_belief
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS


@pytest.fixture(scope="module")
def cup_table_context() -> LearnerContext:
    return build_learner_context(TASKS.get("cup-table"), ArmKinematics())


def test_support_and_prior_are_qmdps(cup_table_context: LearnerContext) -> None:
    qmdp = QmdpLearner()
    qmdp.reset(cup_table_context, np.random.default_rng(0))
    belief = grid_belief(cup_table_context, 11)
    np.testing.assert_array_equal(belief.support, qmdp.theta_grid_)
    np.testing.assert_array_equal(belief.probabilities, qmdp.belief_)
    assert belief.support.shape == (121, 3) and belief.entropy() == 0.0
    np.testing.assert_array_equal(
        belief.mean(cup_table_context.theta0, cup_table_context.theta_max),
        cup_table_context.theta0,
    )
    uniform = grid_belief(cup_table_context, 11, prior="uniform")
    assert abs(uniform.entropy() - np.log(121)) < 1e-12
    np.testing.assert_allclose(
        uniform.mean(cup_table_context.theta0, cup_table_context.theta_max), [1.0, 0.5, 0.5]
    )
    with pytest.raises(LearnerError, match=r"^rrc: belief grid .* lower n_grid \(got 400\)"):
        grid_belief(cup_table_context, 400)


def test_update_is_bayes_rule_after_the_transition() -> None:
    support = np.array([[1.0, 0.0], [1.0, 0.5], [1.0, 1.0]])
    belief = GridBelief(support, np.array([1.0, 0.0, 0.0]), np.array([False, True]))
    log_lik = np.log(np.array([0.1, 0.3, 0.6]))
    post = belief.updated(log_lik, switch_prob=0.3)
    prior = np.array([0.8, 0.1, 0.1])  # 0.7 · δ + 0.3 / 3
    expected = prior * np.exp(log_lik) / np.sum(prior * np.exp(log_lik))
    np.testing.assert_allclose(post.probabilities, expected, rtol=1e-12)
    assert post.probabilities is not belief.probabilities  # the old belief is unchanged
    np.testing.assert_array_equal(belief.probabilities, [1.0, 0.0, 0.0])
    np.testing.assert_allclose(
        post.mean(np.array([1.0, 0.0]), np.array([1.0, 1.0])),
        [1.0, expected @ support[:, 1]],
        rtol=1e-12,
    )
    # feedback impossible where the belief has mass: the transition alone, no NaN
    kept = belief.updated(np.array([-np.inf, 0.0, 0.0]), switch_prob=0.0)
    np.testing.assert_array_equal(kept.probabilities, [1.0, 0.0, 0.0])


def test_many_updates_stay_a_distribution() -> None:
    rng = np.random.default_rng(0)
    support = np.stack([np.ones(50), np.linspace(0.0, 1.0, 50)], axis=1)
    belief = GridBelief(support, np.full(50, 0.02), np.array([False, True]))
    for _ in range(200):
        belief = belief.updated(rng.normal(0.0, 30.0, 50), switch_prob=0.0)
        assert np.all(np.isfinite(belief.probabilities)) and np.all(belief.probabilities >= 0)
        assert abs(belief.probabilities.sum() - 1.0) < 1e-12
    assert belief.entropy() < 0.5  # 200 strong random updates concentrate it
    assert belief.mass_near(support[int(np.argmax(belief.probabilities))]) > 0.6
