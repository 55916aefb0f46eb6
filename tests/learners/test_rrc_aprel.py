"""`rrc` on comparisons alone matches APReL's preference posterior and mutual information
(`aprel_reference`, re-written from APReL's source) on the same queries, features and support."""

from __future__ import annotations

import math

import numpy as np
from aprel_reference import (
    mutual_information_bits,
    sampling_belief_posterior,
    softmax_user_preference_loglik,
)
from test_rrc_learner import linear_features, toy_context

from phri_data.learners.rrc.learner import RRCLearner
from phri_data.learners.rrc.likelihood import comparison_log_likelihood, preference_probability
from phri_data.learners.rrc.query import information_gain
from phri_data.schema.feedback import ComparisonRecord


def record(index: int, phi_a: np.ndarray, phi_b: np.ndarray, chosen: int) -> ComparisonRecord:
    path = np.zeros((2, 7))
    times = np.array([0, 1], dtype=np.int64)
    return ComparisonRecord(
        index=index,
        t_ns=index * 10**9,
        response_time_ns=5 * 10**8,
        query="random",
        chosen=chosen,
        waypoints_a_rad=path,
        waypoint_t_a_ns=times,
        ee_path_a_world_m=np.zeros((2, 3)),
        phi_a=phi_a,
        waypoints_b_rad=path,
        waypoint_t_b_ns=times,
        ee_path_b_world_m=np.zeros((2, 3)),
        phi_b=phi_b,
    )


def test_comparison_posterior_matches_aprel() -> None:
    """25 answered queries (Boltzmann answers of θ* = (1, 0.7, 0.2)), β = 1.5: rrc's posterior
    (uniform prior on its grid, no transition) equals APReL's on that grid to 1e-12."""
    rng = np.random.default_rng(4)
    beta = 1.5
    rrc = RRCLearner(prior="uniform", switch_prob=0.0, beta_comparison=beta, n_grid=6)
    rrc.reset(toy_context(linear_features), np.random.default_rng(0))
    assert rrc.belief_ is not None
    support = rrc.belief_.support
    theta_star = np.array([1.0, 0.7, 0.2])
    dataset = []
    for k in range(25):
        phi_a, phi_b = rng.uniform(0.0, 2.0, 3), rng.uniform(0.0, 2.0, 3)
        chosen = int(rng.random() >= 1.0 / (1.0 + math.exp(theta_star @ (phi_a - phi_b))))
        rrc.observe_feedback(record(k, phi_a, phi_b, chosen))
        dataset.append(([(-phi_a).tolist(), (-phi_b).tolist()], chosen))
    reference = sampling_belief_posterior(support.tolist(), dataset, beta)
    np.testing.assert_allclose(rrc.belief_.probabilities, reference, rtol=1e-9, atol=1e-12)
    assert rrc.belief_.entropy() < math.log(len(support)) - 0.2  # the answers told something
    expected_mean = reference @ support
    np.testing.assert_allclose(np.asarray(rrc.theta_)[1:], expected_mean[1:], atol=1e-12)


def test_each_likelihood_matches_softmax_user() -> None:
    rng = np.random.default_rng(1)
    support = rng.uniform(0.0, 1.0, (7, 3))
    phi_a, phi_b = rng.uniform(0.0, 3.0, 3), rng.uniform(0.0, 3.0, 3)
    for chosen in (0, 1):
        ours = comparison_log_likelihood(support, phi_a, phi_b, chosen, 2.5)
        theirs = [softmax_user_preference_loglik(w, [-phi_a, -phi_b], chosen, 2.5) for w in support]
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-12)


def test_information_gain_is_aprels_mutual_information() -> None:
    """For a uniform belief (APReL's equally weighted samples), rrc's information gain in nats
    is APReL's mutual information in bits times ln 2."""
    rng = np.random.default_rng(2)
    support = rng.uniform(0.0, 1.0, (9, 3))
    weights = np.full(9, 1.0 / 9.0)
    for _ in range(4):
        phi_a, phi_b = rng.uniform(0.0, 3.0, 3), rng.uniform(0.0, 3.0, 3)
        p_a = preference_probability(support, phi_a, phi_b, 1.2)
        ours = float(information_gain(weights, p_a[:, None])[0])
        theirs = mutual_information_bits([[p, 1.0 - p] for p in p_a])
        assert abs(ours - theirs * math.log(2.0)) < 1e-12
