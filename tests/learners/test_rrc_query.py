"""`rrc`'s comparison queries: information gain and volume removal by definition, and active
queries beat random ones on a toy preference problem."""

from __future__ import annotations

import numpy as np

from phri_data.learners.rrc.belief import GridBelief
from phri_data.learners.rrc.likelihood import comparison_log_likelihood, preference_probability
from phri_data.learners.rrc.query import (
    candidate_indices,
    candidate_pairs,
    information_gain,
    select_pair,
    volume_removal,
)

SUPPORT = np.array([[1.0, w] for w in np.linspace(0.0, 1.0, 6)])
"""Six θ = (1, w): the efficiency weight fixed, one learned weight, as the study tasks."""
BETA = 4.0


def test_information_gain_is_the_mutual_information() -> None:
    rng = np.random.default_rng(0)
    weights = rng.dirichlet(np.ones(6))
    p_a = rng.uniform(0.0, 1.0, (6, 3))
    for q in range(3):
        joint = np.stack([weights * p_a[:, q], weights * (1.0 - p_a[:, q])], axis=1)  # (θ, y)
        marginal = joint.sum(axis=0)
        mi = np.sum(joint * np.log(joint / (weights[:, None] * marginal[None, :])))
        assert abs(information_gain(weights, p_a)[q] - mi) < 1e-12
        p_bar = marginal[0]
        assert abs(volume_removal(weights, p_a)[q] - (1.0 - p_bar**2 - (1 - p_bar) ** 2)) < 1e-12
    # a point-mass belief learns nothing from any answer
    assert np.all(np.abs(information_gain(np.eye(6)[2], p_a)) < 1e-12)


def test_pairs_of_equal_features_are_never_asked() -> None:
    phi = np.array([[1.0, 2.0], [1.0, 2.0], [0.0, 1.0]])
    np.testing.assert_array_equal(candidate_pairs(phi), [[0, 2], [1, 2]])
    none = select_pair(
        np.full(6, 1 / 6), SUPPORT, phi[:2], BETA, "info-gain", np.random.default_rng(0)
    )
    assert none is None
    weights = np.array([0.05, 0.6, 0.05, 0.1, 0.1, 0.1])
    picks = candidate_indices(weights, 4, np.random.default_rng(0))
    assert picks[0] == 1 and len(set(picks)) == 4


def queries_to_learn(rule: str, seed: int, cap: int = 100) -> int:
    """Comparisons until the belief puts mass > 0.9 on the true θ (cap if never): a uniform
    prior on SUPPORT, 12 candidate feature vectors in [0, 3]², a Boltzmann teacher of the
    learner's own β."""
    rng = np.random.default_rng(seed)
    pool = rng.uniform(0.0, 3.0, (12, 2))
    true = SUPPORT[rng.integers(len(SUPPORT))]
    belief = GridBelief(SUPPORT, np.full(6, 1 / 6), np.array([False, True]))
    query_rng = np.random.default_rng(1000 + seed)
    for n in range(1, cap + 1):
        picked = select_pair(belief.probabilities, SUPPORT, pool, BETA, rule, query_rng)
        assert picked is not None
        i, j, kind = picked
        assert kind == ("random" if rule == "random" else "active")
        p_a = float(preference_probability(true[None, :], pool[i], pool[j], BETA)[0])
        chosen = int(rng.random() >= p_a)
        log_lik = comparison_log_likelihood(SUPPORT, pool[i], pool[j], chosen, BETA)
        belief = belief.updated(log_lik, switch_prob=0.0)
        if belief.mass_near(true) > 0.9:
            return n
    return cap


def test_information_gain_needs_far_fewer_queries_than_random() -> None:
    """Over 24 teachers: about 13 queries on average against about 83 for random pairs (most
    random runs hit the cap of 100, which only flatters random)."""
    active = np.mean([queries_to_learn("info-gain", s) for s in range(24)])
    random = np.mean([queries_to_learn("random", s) for s in range(24)])
    assert active < 0.5 * random, (active, random)
