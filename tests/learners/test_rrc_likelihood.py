"""`rrc` likelihoods against brute-force enumeration, and the groundings of C."""

from __future__ import annotations

import math

import numpy as np
import pytest

from phri_data.humans.stopping import StopChoices
from phri_data.learners.rrc import grounding, likelihood
from phri_data.planning.trajectory import Trajectory

SUPPORT = np.array([[1.0, 0.0], [1.0, 0.5], [0.2, 1.0], [0.0, 2.0]])
"""Four 2-D θ (K = 4)."""


def brute_force(theta: np.ndarray, phi: np.ndarray, chosen: int, beta: float) -> float:
    """log P(chosen | θ) by enumerating C with math.exp, no vectorisation."""
    weights = [math.exp(-beta * float(np.dot(theta, row))) for row in phi]
    return math.log(weights[chosen] / sum(weights))


@pytest.mark.parametrize("n_choices", [3, 4, 5])
@pytest.mark.parametrize("beta", [0.3, 2.0])
def test_every_kind_matches_enumeration(n_choices: int, beta: float) -> None:
    rng = np.random.default_rng(n_choices)
    phi = rng.uniform(-2.0, 2.0, (n_choices, 2))
    expected = np.array([[brute_force(t, phi, c, beta) for c in range(n_choices)] for t in SUPPORT])
    for c in range(n_choices):
        got = likelihood.choice_log_likelihood(SUPPORT, phi, c, beta)
        np.testing.assert_allclose(got, expected[:, c], rtol=0, atol=1e-12)
    np.testing.assert_allclose(
        likelihood.correction_log_likelihood(SUPPORT, phi[0], phi[1:], beta),
        expected[:, 0],
        atol=1e-12,
    )
    np.testing.assert_allclose(
        likelihood.demonstration_log_likelihood(SUPPORT, phi[0], phi[1:], beta),
        expected[:, 0],
        atol=1e-12,
    )
    # the choice probabilities of each θ sum to 1
    np.testing.assert_allclose(np.exp(expected).sum(axis=1), 1.0, atol=1e-12)


@pytest.mark.parametrize("beta", [0.3, 2.0])
def test_estop_matches_enumeration_of_run_plus_completion(beta: float) -> None:
    rng = np.random.default_rng(7)
    phi_run = rng.uniform(0.0, 3.0, (4, 2))
    remaining = np.array([0.75, 0.5, 0.25, 0.0])
    completion = rng.uniform(0.0, 4.0, len(SUPPORT))  # J*(θ_k)
    for c in range(4):
        choices = StopChoices(np.arange(1.0, 5.0), phi_run, remaining, c)
        got = likelihood.estop_log_likelihood(SUPPORT, choices, completion, beta)
        for k, theta in enumerate(SUPPORT):
            costs = [float(theta @ phi_run[s]) + remaining[s] * completion[k] for s in range(4)]
            weights = [math.exp(-beta * cost) for cost in costs]
            assert got[k] == pytest.approx(math.log(weights[c] / sum(weights)), abs=1e-12)


def test_comparison_is_the_bradley_terry_softmax() -> None:
    phi_a, phi_b = np.array([0.5, 1.5]), np.array([1.0, 0.2])
    for chosen in (0, 1):
        expected = [brute_force(t, np.stack([phi_a, phi_b]), chosen, 1.7) for t in SUPPORT]
        got = likelihood.comparison_log_likelihood(SUPPORT, phi_a, phi_b, chosen, 1.7)
        np.testing.assert_allclose(got, expected, atol=1e-12)
    p_a = likelihood.preference_probability(SUPPORT, phi_a, phi_b, 1.7)
    np.testing.assert_allclose(
        p_a, np.exp(likelihood.comparison_log_likelihood(SUPPORT, phi_a, phi_b, 0, 1.7)), atol=1e-12
    )


def test_per_feature_beta_is_a_diagonal_cost() -> None:
    phi = np.array([[1.0, 2.0], [0.0, 1.0], [2.0, 0.0]])
    beta = np.array([0.5, 3.0])
    expected = [brute_force(t * beta, phi, 1, 1.0) for t in SUPPORT]
    np.testing.assert_allclose(
        likelihood.choice_log_likelihood(SUPPORT, phi, 1, beta), expected, atol=1e-12
    )


def test_large_costs_stay_finite() -> None:
    phi = np.array([[1e4, 0.0], [0.0, 1e4], [0.0, 0.0]])
    got = likelihood.choice_log_likelihood(SUPPORT * 1e3, phi, 0, 10.0)
    assert np.all(np.isfinite(got) | (got == -np.inf)) and np.all(got <= 0.0)
    assert np.all(np.isfinite(got[1:]))


def test_scaled_pushes_span_the_other_way_to_just_short_of_the_observed() -> None:
    tau = np.array([3.0, -4.0, 0.0, 0.0, 0.0, 0.0, 12.0])
    pushes = grounding.scaled_pushes(tau, 8)
    assert pushes.shape == (8, 7)
    np.testing.assert_allclose(pushes[0], -tau)  # the other way, same effort
    np.testing.assert_allclose(pushes[4], 0.0)  # no push
    np.testing.assert_allclose(pushes[-1], 0.75 * tau)  # the observed push itself is not there
    assert np.all(np.linalg.norm(pushes, axis=1) <= 13.0 + 1e-12)


def _path_features(xi: np.ndarray) -> np.ndarray:
    """Φ = (path length in joint space, final joint-0 angle)."""
    return np.array([np.sum(np.linalg.norm(np.diff(xi, axis=0), axis=1)), xi[-1, 0]])


def test_estop_choices_ground_the_run_to_t_and_the_share_left() -> None:
    grid = np.linspace(0.0, 2.0, 5)  # 0, 0.5, ..., 2.0
    plan_q = np.outer(grid, np.ones(7))  # joint angles = t
    plan = Trajectory(plan_q, grid)
    executed_t = np.array([0.0, 0.4, 0.7])
    executed_q = np.outer(executed_t, np.ones(7))
    choices = grounding.estop_choices(
        _path_features, grid, executed_t, executed_q, plan, 0.7, from_s=0.7
    )
    # a reacting press: itself and the later waypoint times; the last is "no stop"
    np.testing.assert_allclose(choices.times_s, [0.7, 1.0, 1.5, 2.0])
    assert choices.chosen == 0
    # the run to 0.7 ends at q = 0.7 (no held waypoints); never stopping runs the whole plan
    np.testing.assert_allclose(choices.phi_run[0], [0.7 * np.sqrt(7), 0.7], atol=1e-12)
    np.testing.assert_allclose(choices.phi_run[-1], [2.0 * np.sqrt(7), 2.0], atol=1e-12)
    # waypoints summed: 0.5, 0.7 → 2 of 4; 1.0 → 2; 1.5 → 3; 2.0 → 4
    np.testing.assert_allclose(choices.remaining, [0.5, 0.5, 0.25, 0.0])
    decided_at_0 = grounding.estop_choices(
        _path_features, grid, executed_t, executed_q, plan, 0.7, from_s=0.0
    )
    np.testing.assert_allclose(decided_at_0.times_s, [0.5, 0.7, 1.0, 1.5, 2.0])
    assert decided_at_0.chosen == 1


def test_demonstration_choices_keep_the_end_points() -> None:
    path = np.outer(np.linspace(0.0, 1.0, 9), np.ones(7))
    seen = []
    phi = grounding.demonstration_choices(
        lambda xi: (seen.append(xi), np.array([xi[0, 0], xi[-1, 0], xi[1:-1].sum()]))[1],
        path,
        n_samples=6,
        step_rad=0.1,
        n_deform=3,
        rng=np.random.default_rng(1),
    )
    assert phi.shape == (7, 3)
    np.testing.assert_array_equal(phi[:, :2], np.tile([0.0, 1.0], (7, 1)))
    moved = [float(np.max(np.abs(xi - path))) for xi in seen[1:]]
    assert all(0.01 < m < 0.5 for m in moved)
