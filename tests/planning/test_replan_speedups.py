"""The replanning speed-ups change no number: the study cost's one-pass kinematics and the
optimiser's reuse of exact costs give, bit for bit, what the plain computations give."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from phri_data.planning.optimizer import TrajectoryOptimizer
from phri_data.planning.study_planner import StudyCostFeatures, StudyPlanner
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS, Task
from phri_data.tasks import features as feat

KIN = ArmKinematics()


def _reference(cost: StudyCostFeatures, xi: np.ndarray, smoothing: float) -> tuple:
    """The study cost the plain way: the task's features, keep-out rows replaced by
    `speed_weighted_keepout` (its own FK pass)."""
    values, grads = cost.task.features_and_gradients(xi, KIN, smoothing=smoothing)
    for k, name in enumerate(cost.task.feature_names):
        if name in feat.KEEPOUT_FEATURES:
            center = cost.laptop_center_m if name == "laptop" else cost.human_center_m
            values[k], grads[k] = feat.speed_weighted_keepout(
                xi, KIN, center, feat.KEEPOUT_RADIUS_M, smoothing
            )
    return values, grads


def _cup_and_laptop() -> Task:
    """A study task with a keep-out and two other kinematic features."""
    task = TASKS.get("laptop")
    return dataclasses.replace(
        task,
        name="cup-table-laptop",
        feature_names=("efficiency", "cup", "table", "laptop"),
        theta0=(1.0, 0.0, 0.0, 0.0),
        theta_star=(1.0, 0.5, 0.5, 5.0),
        theta_min=(1.0, 0.0, 0.0, 0.0),
        theta_max=(1.0, 1.0, 1.0, 10.0),
        update_gain=(0.0, 2.0, 2.0, 100.0),
    )


@pytest.mark.parametrize("name", ["laptop", "human", "cup", "cup-table", "mixed"])
def test_study_cost_is_the_plain_computation_bit_for_bit(name: str) -> None:
    task = _cup_and_laptop() if name == "mixed" else TASKS.get(name)
    cost = StudyCostFeatures(task)
    rng = np.random.default_rng(7)
    start, goal = np.asarray(task.start_q_rad), np.asarray(task.goal_q_rad)
    for n_waypoints in (4, 31):
        line = start + np.linspace(0.0, 1.0, n_waypoints)[:, None] * (goal - start)
        xi = line + 0.1 * rng.standard_normal(line.shape)
        for smoothing in (0.0, 0.05):
            values, grads = cost.features_and_gradients(xi, KIN, smoothing=smoothing)
            ref_values, ref_grads = _reference(cost, xi, smoothing)
            np.testing.assert_array_equal(values, ref_values)
            np.testing.assert_array_equal(grads, ref_grads)
            np.testing.assert_array_equal(cost.features(xi, KIN, smoothing=smoothing), values)


@pytest.mark.parametrize("name", ["cup", "table", "laptop"])
def test_reused_exact_costs_equal_fresh_evaluations(name: str) -> None:
    """`PlanResult.cost` (taken from the exact stage's own evaluations where it can) equals one
    fresh exact evaluation at the returned plan, for the dense and the study optimiser."""
    task = TASKS.get(name)
    study = StudyPlanner(task, KIN)
    for opt, n_waypoints in ((TrajectoryOptimizer(task, KIN), 31), (study._warm, 4)):
        start, goal = task.start_q_rad, task.goal_q_rad
        line = np.asarray(start) + np.linspace(0.0, 1.0, n_waypoints)[:, None] * (
            np.asarray(goal) - np.asarray(start)
        )
        result = opt.optimize(task.theta_star, start, goal, n_waypoints, line)
        theta = np.asarray(task.theta_star, dtype=np.float64)
        fresh = opt._objective(theta, line.copy(), 0.0, result.height_penalty_active)
        assert result.cost == fresh(result.waypoints_rad[1:-1].ravel())[0]
        assert result.cost < result.initial_cost
