"""The sequential `tabletop` task: options and their preconditions, what a path did (replay),
features with gradients, the option planner and the context's plans."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from phri_data.errors import TaskError
from phri_data.learners.context import build_learner_context
from phri_data.planning.interpolation import WaypointInterpolator
from phri_data.planning.options import OptionPlanner, TabletopModel, best_option, best_sequence
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS, Task
from phri_data.tasks.tabletop import TABLETOP, TabletopTask

KIN = ArmKinematics()
PLANNER = OptionPlanner(TABLETOP, KIN)
OPTIMUM = ("pick:mug", "place:mug", "pick:box", "place:box", "clear", "home")


def _grid_path(options: tuple[str, ...]) -> np.ndarray:
    """Joint angles (W, 7) of the planned options on the task's waypoint grid."""
    plan = PLANNER.sequence_plan(options)
    return WaypointInterpolator(plan.waypoints_rad, plan.t_s)(TABLETOP.waypoint_times_s())[0]


def test_registered_as_the_sequential_task() -> None:
    task = TASKS.get("tabletop")
    assert task is TABLETOP and isinstance(task, Task) and task.kind == "sequential"
    assert [n for n in TASKS.names() if TASKS.get(n).kind == "sequential"] == ["tabletop"]
    assert task.feature_names == ("path", "unplaced", "untidy", "away")
    assert (task.theta0, task.theta_star) == ((1.0, 0.0, 0.0, 0.0), (1.0, 5.0, 3.0, 5.0))
    assert task.start_q_rad == task.goal_q_rad and task.n_waypoints == 49
    assert task.max_options * task.option_s == task.duration_s == 24.0


def test_preconditions_and_effects_of_the_options() -> None:
    task = TABLETOP
    state = task.initial_state()
    assert task.available(state) == ("pick:mug", "pick:box", "clear", "home")
    state = task.apply(state, "pick:mug")
    assert state.held == "mug" and task.available(state) == ("place:mug", "home")
    with pytest.raises(TaskError, match=r"option 'pick:box' is not available; available: place"):
        task.apply(state, "pick:box")
    state = task.apply(state, "place:mug")
    assert state.placed == ("mug",) and task.available(state) == ("pick:box", "clear", "home")
    wiped = task.apply(state, "clear")  # the box is still on the table: swept off
    assert wiped.lost == ("box",) and not wiped.wiped_empty and task.available(wiped) == ("home",)
    assert task.outcome_features(task.apply(wiped, "home")) == (1.0, 1.0)
    full = task.initial_state()
    for option in OPTIMUM[:5]:
        full = task.apply(full, option)
    assert task.available(full) == ("home",)  # the last slot is home's
    assert task.outcome_features(full) == (0.0, 0.0)


def test_replay_reads_what_the_planned_paths_did() -> None:
    task = TABLETOP
    assert task.succeeded(_grid_path(OPTIMUM), KIN)
    phi = task.features(_grid_path(OPTIMUM), KIN)
    assert phi[1:3].tolist() == [0.0, 0.0] and phi[3] < 1e-9
    phi = task.features(_grid_path(("clear", "home")), KIN)
    assert phi[1:3].tolist() == [2.0, 1.0]  # both objects swept off, wiped while not empty
    phi = task.features(_grid_path(("pick:box", "place:box", "home")), KIN)
    assert phi[1:3].tolist() == [1.0, 1.0]
    # every sequence's features equal the model's prediction of them
    model = TabletopModel(PLANNER, task.theta_star)
    for options in (OPTIMUM, ("pick:box", "place:box", "clear", "home"), ("home",)):
        state, value = model.initial(), 0.0
        for option in options:
            state, reward = model.step(state, option)
            value += reward
        cost = task.cost(task.theta_star, _grid_path(options), KIN)
        assert value == pytest.approx(-cost, abs=1e-9)


def test_a_missed_grasp_leaves_the_object() -> None:
    """The same path 5 cm to the side of the mug (beyond the 3 cm tolerance): not grasped."""
    pos = KIN.ee_positions(_grid_path(OPTIMUM))
    grasp = np.asarray(TABLETOP.objects[0].grasp_world_m)
    near = np.linalg.norm(pos - grasp, axis=1) <= 0.03
    assert near.sum() >= 2  # the hold is two grid samples long
    shifted = pos.copy()
    shifted[near] += [0.05, 0.0, 0.0]
    state = TABLETOP.replay(shifted)
    assert "mug" not in state.placed and "mug" in state.lost  # still on the table at the wipe
    assert TABLETOP.replay(pos).placed == ("mug", "box")


def test_path_and_away_gradients_match_finite_differences() -> None:
    rng = np.random.default_rng(0)
    xi = _grid_path(OPTIMUM)[::6] + rng.normal(0.0, 0.05, (9, 7))
    phi, grads = TABLETOP.features_and_gradients(xi, KIN)
    np.testing.assert_allclose(phi, TABLETOP.features(xi, KIN), rtol=0.0, atol=1e-12)
    assert np.all(grads[1:3] == 0.0)
    h = 1e-6
    for i, j in ((0, 0), (3, 2), (8, 5), (8, 1)):
        bumped = xi.copy()
        bumped[i, j] += h
        numeric = (TABLETOP.features(bumped, KIN) - phi) / h
        for f in (0, 3):
            assert grads[f, i, j] == pytest.approx(numeric[f], abs=1e-4)


def test_the_planner_reaches_every_keypose_and_extends_plans_in_place() -> None:
    for option, (above, at) in PLANNER.keyposes.items():
        target = np.asarray(TABLETOP.target_world_m(option))
        assert np.linalg.norm(KIN.ee_position(at) - target) < 1e-3
        assert KIN.ee_position(above)[2] == pytest.approx(target[2] + 0.15, abs=1e-3)
    plan = PLANNER.sequence_plan(OPTIMUM)
    assert plan.t_s[0] == 0.0 and plan.t_s[-1] >= TABLETOP.duration_s
    assert np.all(np.diff(plan.t_s) > 0)
    np.testing.assert_array_equal(plan.waypoints_rad[-1], PLANNER.home_q)
    first = PLANNER.sequence_plan(OPTIMUM[:1])
    longer = PLANNER.extend(first, OPTIMUM[1], 4.0)
    keep = first.t_s <= 4.0 + 1e-9
    np.testing.assert_array_equal(longer.waypoints_rad[: keep.sum()], first.waypoints_rad[keep])
    np.testing.assert_array_equal(
        longer.waypoints_rad[keep.sum() : keep.sum() + 5],
        np.repeat(first.waypoints_rad[keep][-1:], 5, axis=0),
    )  # the 0.5 s pause holds
    speed = np.linalg.norm(np.diff(KIN.ee_positions(plan.waypoints_rad), axis=0), axis=1) / 0.1
    assert speed.max() < 0.8  # m/s between 0.1 s waypoints


def test_the_context_plans_the_best_sequence_under_theta() -> None:
    context = build_learner_context(TABLETOP, KIN)
    optimal = context.plan(context.theta_star, None, 0.0)
    np.testing.assert_array_equal(
        optimal.waypoints_rad, PLANNER.sequence_plan(OPTIMUM).waypoints_rad
    )
    stay = context.plan(context.theta0, None, 0.0)  # θ0: motion only costs
    assert np.abs(stay.waypoints_rad - PLANNER.home_q).max() == 0.0
    assert context.deform(optimal, None, 0.0, 5) is None  # type: ignore[arg-type]
    model = TabletopModel(PLANNER, TABLETOP.theta_star)
    assert best_sequence(model)[0] == OPTIMUM
    state = TABLETOP.apply(TABLETOP.initial_state(), "pick:box")
    assert best_option(model, state) == "place:box"


def test_bad_task_data_names_the_field() -> None:
    with pytest.raises(TaskError, match="tolerance_m must be in"):
        dataclasses.replace(TABLETOP, tolerance_m=0.2)
    with pytest.raises(TaskError, match="objects need distinct names"):
        dataclasses.replace(TABLETOP, objects=(TABLETOP.objects[0], TABLETOP.objects[0]))
    with pytest.raises(TaskError, match="6 options exceed duration_s"):
        dataclasses.replace(TABLETOP, duration_s=20.0)
    with pytest.raises(TaskError, match="no option 'pick:cup'"):
        TABLETOP.target_world_m("pick:cup")
    assert isinstance(TABLETOP, TabletopTask)
