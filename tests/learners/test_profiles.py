"""Learner profiles: the dense planner by name; the CoRL 2017 study robot's planner and rules."""

from __future__ import annotations

import numpy as np
import pytest

from phri_data.errors import RegistryError
from phri_data.learners.base import Observation
from phri_data.learners.context import build_learner_context
from phri_data.learners.profiles import PROFILES, default_profile, study_index_deformation
from phri_data.planning.study_planner import StudyCostFeatures, coarse_waypoints, upsample
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS
from phri_data.tasks.features import LAPTOP_CENTER_WORLD_M, speed_weighted_keepout


def _obs(t_s: float, tau: float = 5.0) -> Observation:
    z7 = np.zeros(7)
    return Observation(t_s, z7, z7, np.full(7, tau), True, np.zeros(3), np.zeros(6))


def test_registry_names_and_defaults() -> None:
    assert PROFILES.names() == ["corl2017", "dense"]
    assert default_profile("iact-corl2017") == "corl2017"
    assert default_profile("simulation") == default_profile(None) == "dense"
    with pytest.raises(RegistryError, match="valid: corl2017, dense"):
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
