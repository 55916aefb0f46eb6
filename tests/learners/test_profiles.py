"""Learner profiles: the dense planner by name; the CoRL 2017 and HRI 2018 study robots'
planners and rules."""

from __future__ import annotations

import numpy as np
import pytest

from phri_data.errors import RegistryError
from phri_data.learners.base import Observation
from phri_data.learners.context import build_learner_context
from phri_data.learners.onefeat import OneFeatureLearner
from phri_data.learners.profiles import (
    PROFILES,
    LoggedPlan,
    SessionLog,
    StudyIndexRule,
    default_profile,
    study_index_deformation,
)
from phri_data.learners.profiles.study import REPLAN_RESET_FRACTION, logged_index
from phri_data.planning.study_planner import StudyCostFeatures, coarse_waypoints, upsample
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS
from phri_data.tasks.features import LAPTOP_CENTER_WORLD_M, speed_weighted_keepout


def _obs(t_s: float, tau: float = 5.0) -> Observation:
    z7 = np.zeros(7)
    return Observation(t_s, z7, z7, np.full(7, tau), True, np.zeros(3), np.zeros(6))


def test_registry_names_and_defaults() -> None:
    assert PROFILES.names() == ["corl2017", "dense", "hri2018"]
    assert default_profile("iact-corl2017") == "corl2017"
    assert default_profile("iact-hri2018") == "hri2018"
    assert default_profile("simulation") == default_profile(None) == "dense"
    with pytest.raises(RegistryError, match="valid: corl2017, dense, hri2018"):
        build_learner_context(TASKS.get("cup"), ArmKinematics(), "nope")


def test_corl2017_plan_is_four_knots_upsampled_from_the_fixed_start() -> None:
    kin = ArmKinematics()
    task = TASKS.get("cup")
    ctx = build_learner_context(task, kin, "corl2017")
    assert ctx.profile == "corl2017" and ctx.mu_rad_per_nm == 0.01
    first = ctx.plan(np.array([1.0, 0.5]), None, 0.0)
    np.testing.assert_allclose(first.t_s, np.arange(31) * 0.5)
    # measured state and time are ignored: the study always replanned from its fixed start
    moved = np.asarray(task.start_q_rad) + 0.2
    again = ctx.plan(np.array([1.0, 0.5]), moved, 7.3, first)
    np.testing.assert_allclose(again.waypoints_rad[0], task.start_q_rad)
    np.testing.assert_allclose(again.waypoints_rad[-1], task.goal_q_rad)
    knots = coarse_waypoints(again)
    assert knots.shape == (4, 7)
    np.testing.assert_allclose(upsample(knots, 15.0).waypoints_rad, again.waypoints_rad)
    # piecewise linear: constant second difference zero inside each 5 s segment
    acc = np.diff(again.waypoints_rad, 2, axis=0)
    inside = [i for i in range(29) if (i + 1) % 10 != 0]
    np.testing.assert_allclose(acc[inside], 0.0, atol=1e-12)
    # a cup weight makes the plan hold the cup more upright than the straight line
    straight = ctx.plan(np.array([1.0, 0.0]), None, 0.0)
    cup = ctx.features(again.waypoints_rad)[1]
    assert cup < ctx.features(straight.waypoints_rad)[1]


def test_corl2017_index_rule_and_end_of_plan() -> None:
    ctx = build_learner_context(TASKS.get("table"), ArmKinematics(), "corl2017")
    plan = ctx.plan(ctx.theta0, None, 0.0)
    xi_r, xi_h = study_index_deformation(plan, _obs(12.99), 0.01, 5) or (None, None)
    assert xi_r is not None and xi_h is not None
    moved = np.flatnonzero(np.any(xi_h.waypoints_rad != xi_r, axis=1))
    np.testing.assert_array_equal(moved, [26, 27, 28, 29, 30])  # int(12.99/0.5)+1 = 26
    moved = study_index_deformation(plan, _obs(2.1), 0.01, 5)
    assert moved is not None
    changed = np.flatnonzero(np.any(moved[1].waypoints_rad != moved[0], axis=1))
    np.testing.assert_array_equal(changed, [5, 6, 7, 8, 9])
    assert study_index_deformation(plan, _obs(13.0), 0.01, 5) is None
    assert study_index_deformation(plan, _obs(16.0), 0.01, 5) is None


def test_speed_weighted_keepout_gradient_matches_finite_differences() -> None:
    kin = ArmKinematics()
    task = TASKS.get("laptop")
    xi = np.linspace(task.start_q_rad, task.goal_q_rad, 4)
    value, grad = speed_weighted_keepout(xi, kin, LAPTOP_CENTER_WORLD_M)
    assert value > 0.0  # the straight line crosses the keep-out disc
    eps = 1e-6
    num = np.zeros_like(xi)
    for i in range(len(xi)):
        for j in range(7):
            hi, lo = xi.copy(), xi.copy()
            hi[i, j] += eps
            lo[i, j] -= eps
            up = speed_weighted_keepout(hi, kin, LAPTOP_CENTER_WORLD_M)[0]
            down = speed_weighted_keepout(lo, kin, LAPTOP_CENTER_WORLD_M)[0]
            num[i, j] = (up - down) / (2 * eps)
    np.testing.assert_allclose(grad, num, atol=1e-5)
    cost = StudyCostFeatures(task).features(xi, kin)
    assert cost[1] == pytest.approx(value)


def test_warm_replans_stay_in_the_trust_box_and_cold_plans_do_not() -> None:
    kin = ArmKinematics()
    task = TASKS.get("cup")
    ctx = build_learner_context(task, kin, "corl2017")
    first = ctx.plan(np.array([1.0, 0.0]), None, 0.0)
    warm = ctx.plan(np.array([1.0, 1.0]), None, 0.0, first)
    step = np.abs(coarse_waypoints(warm) - coarse_waypoints(first))
    assert 0.0 < step.max() <= 0.02 + 1e-9
    cold = ctx.plan(np.array([1.0, 1.0]), None, 0.0)
    assert np.abs(coarse_waypoints(cold) - coarse_waypoints(first)).max() > 0.05


def test_hri2018_settings_and_plan() -> None:
    kin = ArmKinematics()
    task = TASKS.get("hri-table")
    ctx = build_learner_context(task, kin, "hri2018")
    assert (ctx.profile, ctx.mu_rad_per_nm) == ("hri2018", 0.01)
    np.testing.assert_array_equal(ctx.theta_min, [1.0, -1.0, -1.0])
    np.testing.assert_array_equal(ctx.theta_max, [1.0, 1.0, 1.0])
    assert dict(ctx.feature_ranges) == {"cup": 1.87608702, "table": 0.6918574}
    plan = ctx.plan(ctx.theta0, None, 0.0)
    np.testing.assert_allclose(plan.t_s, np.arange(41) * 0.5)
    # window int((t + 0.1) / 0.5) + 1: at 2.39 s waypoints 5..9, at 2.41 s waypoints 6..10
    for t, first in ((2.39, 5), (2.41, 6)):
        moved = ctx.deform(plan, _obs(t), 0.01, 5)
        assert moved is not None
        changed = np.flatnonzero(np.any(moved[1].waypoints_rad != moved[0], axis=1))
        np.testing.assert_array_equal(changed, np.arange(first, first + 5))
    assert ctx.deform(plan, _obs(17.85), 0.01, 5) is not None  # d = 36, 36 + 5 = 41
    assert ctx.deform(plan, _obs(17.95), 0.01, 5) is None


def _log(plan_t: list[float], angles: list[float], interactions: list[float]) -> SessionLog:
    coarse = Trajectory(np.zeros((4, 7)), np.linspace(0.0, 20.0, 4))
    return SessionLog(
        plans=tuple(LoggedPlan(t, coarse) for t in plan_t),
        angle_t_s=np.array(angles),
        interaction_t_s=np.array(interactions),
    )


def test_logged_index_follows_the_joint_readings_and_the_replan_reset() -> None:
    # update at 4.0 s, its replan logged at 4.2 s: the reset falls at 4.0 + 0.55 * 0.2 = 4.11 s
    assert REPLAN_RESET_FRACTION == 0.55
    log = _log([0.0, 4.2], [3.85, 3.95, 4.05, 4.15], [4.0, 4.2])
    # before the first replan: the last reading's index (int((3.95 + 0.1) / 0.5) = 8)
    assert logged_index(log, 4.0, 0.1, 20.0, 41) == 8
    # a reading after the reset sets the index again
    assert logged_index(log, 4.2, 0.1, 20.0, 41) == 8
    late = _log([0.0, 4.2], [3.85, 3.95, 4.05], [4.0, 4.2])
    assert logged_index(late, 4.2, 0.1, 20.0, 41) == 0  # last reading before the reset
    # at or after the plan's end the index is the last waypoint
    assert logged_index(_log([0.0], [19.95], [20.0]), 20.0, 0.1, 20.0, 41) == 40
    rule = StudyIndexRule(0.1, late)
    plan = upsample(np.zeros((4, 7)), 20.0)
    moved = rule(plan, _obs(4.2), 0.01, 5)
    assert moved is not None
    changed = np.flatnonzero(np.any(moved[1].waypoints_rad != moved[0], axis=1))
    np.testing.assert_array_equal(changed, [1, 2, 3, 4, 5])


def test_logged_plans_are_the_plans_in_force() -> None:
    kin = ArmKinematics()
    task = TASKS.get("cup-table")
    knots = np.linspace(0.0, 20.0, 4)
    first = Trajectory(np.tile(np.asarray(task.start_q_rad), (4, 1)), knots)
    second = Trajectory(first.waypoints_rad + 0.1, knots)
    log = SessionLog(
        plans=(LoggedPlan(0.0, first), LoggedPlan(5.3, second)),
        angle_t_s=np.array([0.0]),
        interaction_t_s=np.array([5.0]),
    )
    ctx = build_learner_context(task, kin, "hri2018", log)
    initial = ctx.plan(ctx.theta0, None, 0.0)
    np.testing.assert_allclose(
        initial.waypoints_rad, upsample(first.waypoints_rad, 20).waypoints_rad
    )
    replanned = ctx.plan(np.array([1.0, 0.3, 0.2]), None, 5.0, initial)
    np.testing.assert_allclose(
        replanned.waypoints_rad, np.tile(first.waypoints_rad[0] + 0.1, (41, 1))
    )
    # after the last logged plan, and for any other θ from the start: the profile's planner
    later = ctx.plan(np.array([1.0, 0.3, 0.2]), None, 6.0, replanned)
    assert not np.allclose(later.waypoints_rad, replanned.waypoints_rad)
    star = ctx.plan(ctx.theta_star, None, 0.0)
    assert star.n_waypoints == 41 and not np.allclose(star.waypoints_rad, initial.waypoints_rad)


def test_onefeat_uses_the_profile_ranges_and_its_setting_overrides_them() -> None:
    ctx = build_learner_context(TASKS.get("cup-table"), ArmKinematics(), "hri2018")
    learner = OneFeatureLearner()
    learner.reset(ctx, np.random.default_rng(0))
    assert learner.feature_range_ is not None
    np.testing.assert_allclose(learner.feature_range_, [1.0, 1.87608702, 0.6918574])
    override = OneFeatureLearner(feature_ranges={"cup": 3.0})
    override.reset(ctx, np.random.default_rng(0))
    assert override.feature_range_ is not None
    np.testing.assert_allclose(override.feature_range_, [1.0, 3.0, 0.6918574])
