"""`rrc` as a learner: corrections agree with map's update direction, every feedback kind moves
the belief the right way, queries and settings. A toy context (linear and quadratic features
of two joints, a straight-line planner) keeps these fast; the contract tests run the real tasks.
"""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from phri_data.errors import LearnerError
from phri_data.learners import LEARNERS, FeedbackLearner, Observation
from phri_data.learners.base import Array, LearnerContext
from phri_data.learners.factory import make_learner
from phri_data.learners.map_update import MapLearner
from phri_data.learners.profiles.dense import deform_rest_of_plan
from phri_data.learners.rrc.learner import RRCLearner
from phri_data.planning.trajectory import Trajectory
from phri_data.schema.feedback import ComparisonRecord, DemonstrationRecord, EStopRecord

TIMES = np.linspace(0.0, 10.0, 11)
START, GOAL = np.zeros(7), np.full(7, 1.0)


def toy_context(features: object, theta0: tuple[float, ...] = (1.0, 0.5, 0.5)) -> LearnerContext:
    """Three weights (the first fixed), θ_max 1, gain 2; plans: the straight line start–goal,
    joints 0 and 1 bent down by 0.3 θ_1, 0.3 θ_2 mid-way, from (t, q) over the rest of the
    grid; the dense profile's deformation."""

    def plan(theta: Array, q: Array | None, t_s: float, warm: object = None) -> Trajectory:
        if q is None:
            times, q0 = TIMES.copy(), START
        else:
            later = TIMES[np.greater(TIMES, t_s + 1e-6)]
            times = np.concatenate([[t_s], later]) if later.size else np.array([t_s, t_s + 0.5])
            q0 = q
        s = (times - times[0]) / (times[-1] - times[0])
        bend = np.zeros(7)
        bend[:2] = -0.3 * np.asarray(theta)[1:3]  # higher weights bend joints 0 and 1 down
        return Trajectory(q0 + np.outer(s, GOAL - q0) + np.outer(np.sin(np.pi * s), bend), times)

    return LearnerContext(
        task_name="toy",
        task_kind="objective",
        feature_names=("efficiency", "f1", "f2"),
        theta0=np.array(theta0),
        theta_star=np.array([1.0, 1.0, 0.0]),
        theta_max=np.ones(3),
        update_gain=np.array([0.0, 2.0, 2.0]),
        duration_s=10.0,
        features=features,  # type: ignore[arg-type]
        plan=plan,
        profile="dense",
        theta_min=np.zeros(3),
        mu_rad_per_nm=0.002,
        deform=deform_rest_of_plan,
        feature_ranges={},
    )


def linear_features(xi: Array) -> Array:
    """Φ = (Σ‖Δξ‖², Σ ξ_·0, Σ ξ_·1): linear in the waypoints for the learned weights, so a
    correction's Laplace approximation is exact to first order."""
    return np.array([np.sum(np.diff(xi, axis=0) ** 2), xi[:, 0].sum(), xi[:, 1].sum()])


def push_at(
    context: LearnerContext, t_s: float, tau: Array, interacting: bool = True
) -> Observation:
    q = START + (t_s / 10.0) * (GOAL - START)
    return Observation(t_s, q, np.zeros(7), tau, interacting, np.zeros(3), np.zeros(6))


def test_registered_and_a_feedback_learner() -> None:
    learner = LEARNERS.get("rrc")()
    assert isinstance(learner, RRCLearner) and isinstance(learner, FeedbackLearner)
    assert learner.name == "rrc"


@pytest.mark.parametrize("direction", [(1.0, 0.3), (-0.4, 1.0), (0.7, -0.7)])
def test_correction_moves_the_mean_along_maps_update(direction: tuple[float, float]) -> None:
    """Uniform prior, one correction (two samples, then a quiet one): the posterior mean's
    move over the free weights points along map's −α ΔΦ (cosine > 0.9)."""
    context = toy_context(linear_features)
    tau = np.zeros(7)
    tau[:2] = 20.0 * np.asarray(direction)
    rrc = RRCLearner(prior="uniform", switch_prob=0.0, n_grid=21, n_samples=64, beta_correction=2.0)
    rrc.reset(context, np.random.default_rng(0))
    mean0 = np.array(rrc.theta_)
    mapl = MapLearner()
    mapl.reset(context, np.random.default_rng(0))
    for t_s in (2.05, 2.15):
        rrc.observe(push_at(context, t_s, tau))
    rrc.observe(push_at(context, 2.25, np.zeros(7), interacting=False))
    mapl.observe(push_at(context, 2.05, tau))
    assert rrc.n_updates_["correction"] == 1
    move = np.asarray(rrc.theta_)[1:] - mean0[1:]
    map_move = np.asarray(mapl.theta_)[1:] - 0.5
    cosine = float(move @ map_move / (np.linalg.norm(move) * np.linalg.norm(map_move)))
    assert cosine > 0.9, (move, map_move)
    assert np.linalg.norm(move) > 0.02  # a real move, not round-off


def test_no_interaction_no_update_and_reset_is_theta0() -> None:
    context = toy_context(linear_features, theta0=(1.0, 0.0, 0.0))
    rrc = RRCLearner()
    rrc.reset(context, np.random.default_rng(0))
    np.testing.assert_array_equal(rrc.theta_, context.theta0)
    for t_s in (1.0, 2.0, 3.0):
        rrc.observe(push_at(context, t_s, np.ones(7), interacting=False))
    assert rrc.n_updates_["correction"] == 0 and rrc.plan_version_ == 1
    np.testing.assert_array_equal(rrc.theta_, context.theta0)


def comparison(phi_a: Array, phi_b: Array, chosen: int, index: int = 0) -> ComparisonRecord:
    path = np.zeros((2, 7))
    return ComparisonRecord(
        index,
        0,
        10**9,
        "random",
        chosen,
        path,
        np.array([0, 1]),
        np.zeros((2, 3)),
        phi_a,
        path,
        np.array([0, 1]),
        np.zeros((2, 3)),
        phi_b,
    )


def test_comparisons_concentrate_on_the_preferred_weights() -> None:
    """A teacher with θ* = (1, 1, 0) prefers paths low in f1: the f1 weight rises, f2 falls."""
    context = toy_context(linear_features)
    rrc = RRCLearner(prior="uniform", switch_prob=0.0)
    rrc.reset(context, np.random.default_rng(0))
    rng = np.random.default_rng(5)
    theta_star = np.array([1.0, 1.0, 0.0])
    for k in range(60):
        phi_a, phi_b = rng.uniform(0.0, 3.0, 3), rng.uniform(0.0, 3.0, 3)
        p_a = 1.0 / (1.0 + np.exp(theta_star @ (phi_a - phi_b)))
        rrc.observe_feedback(comparison(phi_a, phi_b, int(rng.random() >= p_a), k))
    assert rrc.n_updates_["comparison"] == 60
    theta = np.asarray(rrc.theta_)
    assert theta[1] > theta[2] + 0.3, theta  # 0.4 to 0.8 apart over teacher seeds 0-7


def quadratic_features(xi: Array) -> Array:
    """Φ = (Σ‖Δξ‖², Σ (ξ_·0 − 0.5)², Σ (ξ_·1 − 0.2)²) over the interior waypoints."""
    inner = xi[1:-1]
    return np.array(
        [
            np.sum(np.diff(xi, axis=0) ** 2),
            np.sum((inner[:, 0] - 0.5) ** 2),
            np.sum((inner[:, 1] - 0.2) ** 2),
        ]
    )


def test_a_demonstration_at_one_features_optimum_raises_its_weight() -> None:
    """The demonstration sits at f1's optimum and 0.3 rad off f2's: deforming it can only raise
    f1, while it could lower f2, so the belief favours a high f1 weight over a high f2 one."""
    context = toy_context(quadratic_features)
    path = np.tile(np.array([0.5, 0.5, 0, 0, 0, 0, 0]), (11, 1))
    record = DemonstrationRecord(
        0,
        0,
        10 * 10**9,
        path,
        TIMES.astype(np.int64) * 10**9,
        np.zeros((11, 3)),
        quadratic_features(path),
    )
    rrc = RRCLearner(prior="uniform", switch_prob=0.0, beta_demonstration=50.0, n_samples=64)
    rrc.reset(context, np.random.default_rng(2))
    rrc.observe_feedback(record)
    theta = np.asarray(rrc.theta_)
    assert rrc.n_updates_["demonstration"] == 1 and theta[1] > theta[2] + 0.2, theta


def keep_out_features(xi: Array) -> Array:
    """Φ = (0, 10 Σ max(0, 0.3 − ‖(ξ_·0, ξ_·1) − (0.5, 0.5)‖), 0): a keep-out disc of joints 0
    and 1 that the θ0 plan crosses mid-way and plans of θ_1 ≥ 1 pass outside."""
    d = np.hypot(xi[1:, 0] - 0.5, xi[1:, 1] - 0.5)
    return np.array([0.0, 10.0 * np.sum(np.maximum(0.3 - d, 0.0)), 0.0])


def test_an_estop_at_the_keep_out_zone_raises_its_weight() -> None:
    """The robot follows its plan; the person stops it 0.2 s after it enters the disc. Under a
    high θ_1 the coming part of the plan costs more than the rest of the person's own plan,
    under θ_1 = 0 every stop costs the same: θ_1 = 0 loses more than half its mass (0.41 of
    the prior's) and the mean rises from 0.5 to 0.62."""
    context = toy_context(keep_out_features)
    rrc = RRCLearner(prior="uniform", switch_prob=0.0)
    rrc.reset(context, np.random.default_rng(0))
    prior_mean = float(np.asarray(rrc.theta_)[1])
    assert rrc.belief_ is not None
    zero = rrc.belief_.support[:, 1] == 0.0
    prior_zero = float(rrc.belief_.probabilities[zero].sum())
    plan = rrc.plan()
    fine_t = np.arange(0.1, 10.0, 0.1)
    fine_q = np.stack([np.interp(fine_t, plan.t_s, plan.waypoints_rad[:, j]) for j in range(7)], 1)
    inside = np.hypot(fine_q[:, 0] - 0.5, fine_q[:, 1] - 0.5) < 0.3
    t_stop = float(fine_t[np.argmax(inside)]) + 0.2
    for t_s, q in zip(fine_t, fine_q, strict=True):
        if t_s >= t_stop - 1e-9:
            break
        rrc.observe(Observation(t_s, q, np.zeros(7), np.zeros(7), False, np.zeros(3), np.zeros(6)))
    q_stop = np.array([np.interp(t_stop, plan.t_s, plan.waypoints_rad[:, j]) for j in range(7)])
    rrc.observe_feedback(EStopRecord(0, round(t_stop * 1e9), "keep-out", q_stop, np.zeros(3)))
    theta = np.asarray(rrc.theta_)
    assert rrc.n_updates_["estop"] == 1 and theta[1] > prior_mean + 0.06, theta
    assert float(rrc.belief_.probabilities[zero].sum()) < 0.6 * prior_zero
    assert abs(rrc.plan().t_s[0] - t_stop) < 1e-9  # replanned from the stop


def test_propose_comparison_asks_two_different_candidates() -> None:
    context = toy_context(linear_features)
    for query in ("info-gain", "volume-removal", "random"):
        rrc = RRCLearner(query=query)
        rrc.reset(context, np.random.default_rng(0))
        a, b, kind = rrc.propose_comparison(12.0, np.random.default_rng(1))
        assert kind == ("random" if query == "random" else "active")
        state = json.loads(json.dumps(rrc.state_dict(), allow_nan=False))
        assert state["last_query"]["query"] == kind and len(state["last_query"]["pair"]) == 2
        assert a.t_s[0] == 0.0 and b.t_s[0] == 0.0


@pytest.mark.parametrize(
    ("key", "value", "message"),
    [
        ("beta_comparison", "0", "beta_comparison must be in"),
        ("beta_correction", "nan", "beta_correction must be in"),
        ("query", "best", "query must be one of info-gain, volume-removal, random, got 'best'"),
        ("prior", "flat", "prior must be one of point-mass, uniform"),
        ("switch_prob", "0", "switch_prob 0 with prior point-mass"),
        ("n_samples", "0", "n_samples must be an integer"),
        ("demo_step_rad", "inf", "demo_step_rad must be in"),
    ],
)
def test_bad_settings_are_one_line_errors(key: str, value: str, message: str) -> None:
    with pytest.raises(LearnerError, match=f"^rrc: {message}"):
        make_learner("rrc", {key: value})


def test_feedback_closes_an_open_correction_and_its_plan_is_not_a_deformation() -> None:
    """A comparison arriving mid-correction first closes the correction (one update), then
    updates on itself; the plan it causes is logged as planned, not deformed."""
    context = toy_context(linear_features)
    rrc = RRCLearner(prior="uniform", switch_prob=0.0, beta_correction=2.0)
    rrc.reset(context, np.random.default_rng(0))
    tau = np.zeros(7)
    tau[0] = 20.0
    rrc.observe(push_at(context, 2.05, tau))
    assert rrc.deformed_ is not None and rrc.n_updates_["correction"] == 0
    rrc.observe_feedback(comparison(np.array([1.0, 0.0, 3.0]), np.array([1.0, 3.0, 0.0]), 0))
    assert rrc.n_updates_["correction"] == 1 and rrc.n_updates_["comparison"] == 1
    assert rrc.deformed_ is None and rrc.plan_version_ >= 2


def run_every_kind(seed: int) -> RRCLearner:
    """A correction, a demonstration, a comparison the learner proposed, and an e-stop."""
    context = toy_context(quadratic_features)
    rrc = RRCLearner(n_samples=8)
    rrc.reset(context, np.random.default_rng(seed))
    tau = np.zeros(7)
    tau[1] = -25.0
    for t_s, interacting in ((2.05, True), (2.15, True), (2.25, False)):
        rrc.observe(push_at(context, t_s, tau, interacting))
    path = np.tile(np.array([0.5, 0.2, 0, 0, 0, 0, 0]), (11, 1))
    rrc.observe_feedback(
        DemonstrationRecord(
            0,
            3 * 10**9,
            4 * 10**9,
            path,
            TIMES.astype(np.int64) * 10**8,
            np.zeros((11, 3)),
            quadratic_features(path),
        )
    )
    a, b, _ = rrc.propose_comparison(5.0, np.random.default_rng(seed + 1))
    phi_a, phi_b = quadratic_features(a.waypoints_rad), quadratic_features(b.waypoints_rad)
    rrc.observe_feedback(comparison(phi_a, phi_b, 0))
    rrc.observe_feedback(EStopRecord(0, 6 * 10**9, "boltzmann", np.full(7, 0.5), np.zeros(3)))
    return rrc


def test_same_seed_same_posterior_over_every_kind() -> None:
    first, second = run_every_kind(3), run_every_kind(3)
    assert first.belief_ is not None and second.belief_ is not None
    np.testing.assert_array_equal(first.belief_.probabilities, second.belief_.probabilities)
    np.testing.assert_array_equal(first.plan().waypoints_rad, second.plan().waypoints_rad)
    assert first.n_updates_ == {"correction": 1, "comparison": 1, "demonstration": 1, "estop": 1}
    assert np.all(np.isfinite(first.belief_.probabilities))
    json.dumps(first.state_dict(), allow_nan=False)


def test_a_later_episode_keeps_the_belief() -> None:
    learner = run_every_kind(0)
    assert learner.belief_ is not None
    kept, theta = learner.belief_.probabilities.copy(), np.array(learner.theta_)
    context = toy_context(quadratic_features)
    learner.reset(dataclasses.replace(context, episode=1), np.random.default_rng(9))
    np.testing.assert_array_equal(learner.belief_.probabilities, kept)
    np.testing.assert_allclose(learner.theta_, theta)
    assert learner.n_updates_["estop"] == 1 and learner.plan_version_ == 1
    learner.reset(context, np.random.default_rng(9))  # episode 0 forgets
    np.testing.assert_array_equal(learner.theta_, context.theta0)
    assert learner.n_updates_["estop"] == 0
