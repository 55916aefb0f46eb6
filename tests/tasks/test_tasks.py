"""Study tasks: registry, constants, features against an independent loop, analytic gradients."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from phri_data.errors import RegistryError, TaskError
from phri_data.robot.description import STUDY_JOINT_OFFSET_RAD
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import TASKS, StudyTask, Task
from phri_data.tasks import features as feat
from phri_data.tasks.study import STUDY_CONFIGS_DEG

OBJECTIVE = [n for n in TASKS.names() if TASKS.get(n).kind == "objective"]
CORL = [n for n in OBJECTIVE if getattr(TASKS.get(n), "study", "") == "corl2017"]


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def straight_line(task: Task, n: int | None = None) -> np.ndarray:
    start, goal = np.asarray(task.start_q_rad), np.asarray(task.goal_q_rad)
    frac = np.linspace(0.0, 1.0, n or task.n_waypoints)[:, None]
    return start + frac * (goal - start)


def test_registry_holds_every_task() -> None:
    assert TASKS.names() == [
        "cup",
        "cup-table",
        "hri-table",
        "human",
        "laptop",
        "reach",
        "table",
        "tabletop",
        "transport",
    ]
    assert sorted(OBJECTIVE) == ["cup", "cup-table", "hri-table", "human", "laptop", "table"]
    assert sorted(CORL) == ["cup", "human", "laptop", "table"]
    for name in TASKS.names():
        task = TASKS.get(name)
        assert isinstance(task, Task)
        assert task.name == name
    valid = "valid: cup, cup-table, hri-table, human, laptop, reach, table, tabletop"
    with pytest.raises(RegistryError, match=valid):
        TASKS.get("mug")
    with pytest.raises(RegistryError, match="already registered"):
        TASKS.register("cup", TASKS.get("cup"))


@pytest.mark.parametrize(
    ("name", "task_id", "feature", "start", "goal", "w_star", "gain"),
    [
        ("human", 0, "human", "pick_shelf", "place_higher", 10.0, 100.0),
        ("cup", 1, "cup", "pick_shelf", "place_lower", 1.0, 2.0),
        ("table", 2, "table", "pick_basic", "place_lower", 1.0, 2.0),
        ("laptop", 3, "laptop", "pick_basic", "place_higher", 10.0, 100.0),
    ],
)
def test_study_constants(
    name: str, task_id: int, feature: str, start: str, goal: str, w_star: float, gain: float
) -> None:
    task = TASKS.get(name)
    assert isinstance(task, StudyTask)
    assert task.study_task_id == task_id
    assert task.feature_names == ("efficiency", feature)
    assert task.theta0 == (1.0, 0.0)
    assert task.theta_star == (1.0, w_star)
    assert task.update_gain == (0.0, gain)
    assert (task.theta_min, task.theta_max) == ((1.0, 0.0), (1.0, w_star))
    for q, config in ((task.start_q_rad, start), (task.goal_q_rad, goal)):
        expected = np.deg2rad(STUDY_CONFIGS_DEG[config]) + STUDY_JOINT_OFFSET_RAD
        np.testing.assert_allclose(q, expected, atol=1e-12)
    assert (task.duration_s, task.waypoint_dt_s, task.n_waypoints) == (15.0, 0.5, 31)
    np.testing.assert_allclose(task.waypoint_times_s(), np.arange(31) * 0.5)
    np.testing.assert_allclose(task.clip_theta([3.0, 50.0]), [1.0, w_star])
    np.testing.assert_allclose(task.clip_theta([0.0, -2.0]), [1.0, 0.0])


def test_hri2018_cup_table_constants() -> None:
    task = TASKS.get("cup-table")
    assert isinstance(task, StudyTask)
    assert (task.study, task.study_task_id) == ("hri2018", 2)
    assert task.feature_names == ("efficiency", "cup", "table")
    assert (task.theta0, task.theta_star) == ((1.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    assert task.update_gain == (0.0, 2.0, 2.0)
    assert (task.theta_min, task.theta_max) == ((1.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    np.testing.assert_allclose(
        task.start_q_rad,
        np.deg2rad(STUDY_CONFIGS_DEG["pick_basic_EEtilt"]) + STUDY_JOINT_OFFSET_RAD,
        atol=1e-12,
    )
    np.testing.assert_allclose(
        task.goal_q_rad,
        np.deg2rad(STUDY_CONFIGS_DEG["place_pose"]) + STUDY_JOINT_OFFSET_RAD,
        atol=1e-12,
    )


def test_hri2018_table_task_learns_cup_and_table_over_20_s() -> None:
    task = TASKS.get("hri-table")
    assert isinstance(task, StudyTask)
    assert (task.study, task.study_task_id) == ("hri2018", 1)
    assert task.feature_names == ("efficiency", "cup", "table")
    assert (task.theta0, task.theta_star) == ((1.0, 0.0, 0.0), (1.0, 0.0, 1.0))
    assert (task.update_gain, task.theta_max) == ((0.0, 2.0, 2.0), (1.0, 1.0, 1.0))
    assert (task.duration_s, task.n_waypoints) == (20.0, 41)
    assert TASKS.get("cup-table").n_waypoints == 41
    table = TASKS.get("table")
    assert (task.start_q_rad, task.goal_q_rad) == (table.start_q_rad, table.goal_q_rad)


@pytest.mark.parametrize(("name", "digit"), [("cup-table", 2), ("hri-table", 1)])
def test_hri2018_start_goal_match_the_logged_plans(
    shared_datasets: Path, name: str, digit: int
) -> None:
    """Every logged plan of an HRI 2018 task starts at its start; the original (t = 0) plans
    end at its goal."""
    import json

    folder = shared_datasets / "iact_hri2018" / "replanned"
    task = TASKS.get(name)
    files = sorted(folder.glob(f"replanned*{digit}[AB]?.json"))
    assert len(files) == 48
    tol = np.deg2rad(0.01)
    for path in files:
        logged = json.loads(path.read_text())
        for plan in (np.asarray(v) + STUDY_JOINT_OFFSET_RAD for v in logged.values() if v):
            np.testing.assert_allclose(plan[0], task.start_q_rad, atol=tol)
        original = np.asarray(logged["0.0"]) + STUDY_JOINT_OFFSET_RAD
        np.testing.assert_allclose(original[-1], task.goal_q_rad, atol=tol)


def test_start_goal_match_the_study_original_plans(shared_datasets: Path) -> None:
    """The first/last waypoint of each task's original plan is the configured start/goal."""
    folder = shared_datasets / "iact_corl2017" / "original"
    for name in CORL:
        task = TASKS.get(name)
        files = sorted(folder.glob(f"original?{task.study_task_id}A1.csv"))
        assert files, f"no original plans for task {task.study_task_id}"
        for path in files[:3]:
            rows = [line.split(",")[1:] for line in path.read_text().splitlines() if line]
            plan = np.array(rows, dtype=np.float64).T + STUDY_JOINT_OFFSET_RAD  # (W, 7) URDF
            np.testing.assert_allclose(plan[0], task.start_q_rad, atol=np.deg2rad(0.1))
            np.testing.assert_allclose(plan[-1], task.goal_q_rad, atol=np.deg2rad(0.1))


def test_tasks_are_frozen() -> None:
    task = TASKS.get("cup")
    with pytest.raises(dataclasses.FrozenInstanceError):
        task.theta_star = (1.0, 2.0)  # type: ignore[misc]
    with pytest.raises(TaskError, match="theta_star"):
        dataclasses.replace(task, theta_star=(1.0,))  # type: ignore[type-var]


def test_batched_kinematics_equal_pinocchio(kin: ArmKinematics) -> None:
    qs = np.random.default_rng(3).uniform(-6.0, 6.0, size=(50, 7))
    pos, rot, jac = kin.ee_poses_and_jacobians(qs)
    pos_only, rot_only = kin.ee_poses_batched(qs)
    for i, q in enumerate(qs):
        p, r, j = kin.pose_and_jacobian(q)
        np.testing.assert_allclose(pos[i], p, atol=1e-12)
        np.testing.assert_allclose(rot[i], r, atol=1e-12)
        np.testing.assert_allclose(jac[i], j, atol=1e-12)
    np.testing.assert_array_equal(pos_only, pos)
    np.testing.assert_array_equal(rot_only, rot)


def _loop_features(task: StudyTask, xi: np.ndarray, kin: ArmKinematics) -> np.ndarray:
    """The study's `featurize`, written as its per-waypoint loops over pinocchio calls."""
    out = []
    for name in task.feature_names:
        total = 0.0
        for i in range(1, len(xi)):
            if name == "efficiency":
                total += float(np.linalg.norm(xi[i] - xi[i - 1]) ** 2)
            elif name in ("cup", "table"):
                pos, rot = kin.ee_pose(xi[i])
                total += abs(rot[0, 0]) + abs(rot[1, 0]) if name == "cup" else pos[2]
            else:
                center = np.asarray(
                    task.laptop_center_world_m if name == "laptop" else task.human_center_world_m
                )
                for step in range(4):
                    q = xi[i - 1] + (1.0 + step) / 4.0 * (xi[i] - xi[i - 1])
                    dist = np.linalg.norm(kin.ee_position(q)[:2] - center[:2]) - 0.4
                    total += -dist if dist < 0 else 0.0
        out.append(total)
    return np.array(out)


@pytest.mark.parametrize("name", OBJECTIVE)
def test_features_match_the_study_loops(name: str, kin: ArmKinematics) -> None:
    task = TASKS.get(name)
    assert isinstance(task, StudyTask)
    rng = np.random.default_rng(7)
    xi = straight_line(task) + rng.normal(0.0, 0.1, size=(task.n_waypoints, 7))
    np.testing.assert_allclose(task.features(xi, kin), _loop_features(task, xi, kin), rtol=1e-12)
    values, _ = task.features_and_gradients(xi, kin)
    np.testing.assert_allclose(values, task.features(xi, kin), rtol=1e-13)


def central_differences(task: Task, xi: np.ndarray, kin: ArmKinematics, **kw: float) -> np.ndarray:
    eps = 1e-6
    grad = np.zeros((len(task.feature_names), *xi.shape))
    for i in range(xi.shape[0]):
        for j in range(xi.shape[1]):
            plus, minus = xi.copy(), xi.copy()
            plus[i, j] += eps
            minus[i, j] -= eps
            grad[:, i, j] = (task.features(plus, kin, **kw) - task.features(minus, kin, **kw)) / (
                2 * eps
            )
    return grad


@pytest.mark.parametrize("smoothing", [0.0, 0.05])
@pytest.mark.parametrize("name", OBJECTIVE)
def test_gradients_match_finite_differences(
    name: str, smoothing: float, kin: ArmKinematics
) -> None:
    task = TASKS.get(name)
    rng = np.random.default_rng(11)
    xi = straight_line(task) + rng.normal(0.0, 0.05, size=(task.n_waypoints, 7))
    values, grads = task.features_and_gradients(xi, kin, smoothing=smoothing)
    assert np.all(values[1:] > 0.1)  # every task feature is active on this trajectory
    assert grads.shape == (len(task.feature_names), task.n_waypoints, 7)
    numeric = central_differences(task, xi, kin, smoothing=smoothing)
    scale = np.abs(grads).max()
    np.testing.assert_allclose(grads, numeric, rtol=1e-5, atol=1e-5 * scale)


def test_first_waypoint_is_excluded_except_through_differences(kin: ArmKinematics) -> None:
    for name in ("cup", "table"):
        task = TASKS.get(name)
        xi = straight_line(task, 6)
        _, grads = task.features_and_gradients(xi, kin)
        assert np.all(grads[1, 0] == 0.0)  # φ(q_0) is not summed


def test_scene_geometry(kin: ArmKinematics) -> None:
    laptop = TASKS.get("laptop").scene(kin)
    assert laptop.table_height_world_m == 0.0
    assert laptop.keepout_center_world_m == pytest.approx((-1.3858 / 2 - 0.1, -0.1, 0.0))
    assert laptop.keepout_radius_m == 0.4
    assert TASKS.get("human").scene(kin).keepout_center_world_m == (0.0, 0.2, 0.0)
    assert TASKS.get("cup").scene(kin).keepout_center_world_m is None
    task = TASKS.get("table")
    scene = task.scene(kin)
    start, goal = np.asarray(task.start_q_rad), np.asarray(task.goal_q_rad)
    np.testing.assert_allclose(scene.start_ee_pos_world_m, kin.ee_position(start))
    np.testing.assert_allclose(scene.goal_ee_pos_world_m, kin.ee_position(goal))
    assert np.linalg.norm(scene.goal_ee_quat_world_xyzw) == pytest.approx(1.0)


def test_bad_inputs_name_the_field(kin: ArmKinematics) -> None:
    task = TASKS.get("cup")
    with pytest.raises(TaskError, match=r"xi must be joint waypoints of shape .*\(31, 6\)"):
        task.features(np.zeros((31, 6)), kin)
    with pytest.raises(TaskError, match="xi contains NaN"):
        task.features(np.full((31, 7), np.nan), kin)
    with pytest.raises(TaskError, match=r"theta must have shape \(2,\)"):
        task.cost([1.0, 2.0, 3.0], straight_line(task), kin)
    with pytest.raises(TaskError, match="smoothing"):
        task.features(straight_line(task), kin, smoothing=-1.0)
    with pytest.raises(TaskError, match="unknown feature 'mug'"):
        feat.evaluate(("mug",), straight_line(task), kin)


def test_cost_is_theta_dot_features(kin: ArmKinematics) -> None:
    task = TASKS.get("laptop")
    xi = straight_line(task)
    assert task.cost([1.0, 10.0], xi, kin) == pytest.approx(
        float(np.dot([1.0, 10.0], task.features(xi, kin)))
    )


waypoint_arrays = st.integers(2, 8).flatmap(
    lambda w: hnp.arrays(np.float64, (w, 7), elements=st.floats(-6.0, 6.0))
)


@settings(max_examples=40, deadline=None)
@given(xi=waypoint_arrays, name=st.sampled_from(OBJECTIVE))
def test_feature_properties(xi: np.ndarray, name: str) -> None:
    kin = ArmKinematics()
    task = TASKS.get(name)
    values, grads = task.features_and_gradients(xi, kin)
    n_feat = len(task.feature_names)
    assert values.shape == (n_feat,) and grads.shape == (n_feat, *xi.shape)
    assert np.all(np.isfinite(values)) and np.all(np.isfinite(grads))
    assert values[0] >= 0.0  # efficiency
    smooth = task.features(xi, kin, smoothing=0.05)
    for k, feature in enumerate(task.feature_names[1:], start=1):
        if feature != "table":  # the table feature is a height and may be negative
            assert values[k] >= 0.0
        # Smoothing lowers |·| and max(0, ·) by at most δ/2 per sample.
        n_samples = (len(xi) - 1) * {"laptop": 4, "human": 4, "cup": 2}.get(feature, 0)
        assert values[k] - 0.025 * n_samples - 1e-12 <= smooth[k] <= values[k] + 1e-12


def test_constant_trajectory_has_zero_efficiency(kin: ArmKinematics) -> None:
    task = TASKS.get("cup")
    xi = np.repeat(np.asarray(task.start_q_rad)[None], 5, axis=0)
    values, grads = task.features_and_gradients(xi, kin)
    assert values[0] == 0.0 and np.all(grads[0] == 0.0)


def test_same_input_same_output(kin: ArmKinematics) -> None:
    for name in TASKS.names():
        task = TASKS.get(name)
        xi = straight_line(task)
        a, ga = task.features_and_gradients(xi, kin)
        b, gb = task.features_and_gradients(xi.copy(), ArmKinematics())
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(ga, gb)
