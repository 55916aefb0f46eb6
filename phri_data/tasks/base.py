"""The `Task` protocol (one for the whole family), the `Scene` it shows, and shared helpers.

A task is data plus pure functions: start/goal joint configurations, timing, feature names,
weights θ (cost form — the planner minimises θᵀΦ(ξ)) and their learning constants, and the
features Φ of a trajectory of joint waypoints ξ (W, 7) with analytic gradients (F, W, 7).
Kinematics are passed in (`phri_data.robot.kinematics.ArmKinematics`, one per worker), so a
task instance holds no mutable state and can be shared freely.

Three kinds implement it:
* ``"objective"`` — the CoRL 2017 study tasks (`phri_data.tasks.study`);
* ``"collaborative"`` — tasks for the RL learners with a Cartesian virtual-impedance model
  (`phri_data.tasks.collaborative`);
* ``"sequential"`` — a sequence of options, e.g. clearing a table (`phri_data.tasks.tabletop`).

Weight vectors are tuples (immutable); `theta_array` turns one into a float64 array.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import TaskError
from phri_data.robot.rotations import quat_from_matrix

if TYPE_CHECKING:
    from phri_data.robot.kinematics import ArmKinematics

Array = NDArray[np.float64]
TaskKind = Literal["objective", "collaborative", "sequential"]

TABLE_HEIGHT_WORLD_M = 0.0
"""Table top height (m): the arm is mounted on the table, base at the world origin, so the
table top is the z = 0 plane (the study planner constrained the EE to z ≥ 0)."""


@dataclass(frozen=True)
class Scene:
    """What a viewer draws for a task; every position in world (m), quaternions xyzw.

    keepout_center_world_m is the laptop (or human) disc centre of a keep-out feature, None
    when the task has none; the disc is ``keepout_radius_m`` wide in xy and extends upwards
    from the table. Start/goal EE poses are those of the task's start/goal configurations.
    """

    table_height_world_m: float
    keepout_center_world_m: tuple[float, float, float] | None
    keepout_radius_m: float
    human_center_world_m: tuple[float, float, float]
    start_ee_pos_world_m: tuple[float, float, float]
    start_ee_quat_world_xyzw: tuple[float, float, float, float]
    goal_ee_pos_world_m: tuple[float, float, float]
    goal_ee_quat_world_xyzw: tuple[float, float, float, float]
    goal_pos_world_m: tuple[float, float, float] | None = None
    """Cartesian goal of a collaborative task (None for objective tasks)."""


@runtime_checkable
class Task(Protocol):
    """One task. Weight tuples have one entry per feature, in `feature_names` order."""

    @property
    def name(self) -> str:
        """Registry name, e.g. ``"cup"``."""
        ...

    @property
    def kind(self) -> TaskKind:
        """``"objective"`` (study tasks), ``"collaborative"`` (RL tasks) or ``"sequential"``."""
        ...

    @property
    def study_task_id(self) -> int | None:
        """Task number in the study logs (0 human, 1 cup, 2 table, 3 laptop), else None."""
        ...

    @property
    def feature_names(self) -> tuple[str, ...]:
        """Names of the F features Φ."""
        ...

    @property
    def theta0(self) -> tuple[float, ...]:
        """Initial weight estimate θ0 (F,)."""
        ...

    @property
    def theta_star(self) -> tuple[float, ...]:
        """True weights θ* (F,) of the simulated person."""
        ...

    @property
    def update_gain(self) -> tuple[float, ...]:
        """Per-feature learning gain α (F,) of the MAP update θ ← θ − α ΔΦ; 0 = fixed weight."""
        ...

    @property
    def theta_min(self) -> tuple[float, ...]:
        """Lower clip bound (F,) of the weights."""
        ...

    @property
    def theta_max(self) -> tuple[float, ...]:
        """Upper clip bound (F,) of the weights."""
        ...

    @property
    def start_q_rad(self) -> tuple[float, ...]:
        """Start configuration (7,), URDF joint angles (rad)."""
        ...

    @property
    def goal_q_rad(self) -> tuple[float, ...]:
        """Goal configuration (7,), URDF joint angles (rad)."""
        ...

    @property
    def duration_s(self) -> float:
        """Planned duration T (s) from start to goal."""
        ...

    @property
    def waypoint_dt_s(self) -> float:
        """Time between plan waypoints (s)."""
        ...

    @property
    def n_waypoints(self) -> int:
        """Waypoints of a full plan, T / dt + 1 (start and goal included)."""
        ...

    def waypoint_times_s(self) -> Array:
        """Times (W,) of the plan waypoints relative to the plan start (s)."""
        ...

    def features(self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0) -> Array:
        """Φ(ξ) (F,) of joint waypoints xi (W, 7).

        ``smoothing`` > 0 asks for a C¹ surrogate of non-smooth features, for the optimiser
        only (see `phri_data.tasks.features`); 0 gives the exact features.
        """
        ...

    def features_and_gradients(
        self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0
    ) -> tuple[Array, Array]:
        """Φ(ξ) (F,) and ∂Φ/∂ξ (F, W, 7)."""
        ...

    def cost(self, theta: Sequence[float] | Array, xi: Array, kinematics: ArmKinematics) -> float:
        """θᵀΦ(ξ), the cost the planner minimises."""
        ...

    def clip_theta(self, theta: Sequence[float] | Array) -> Array:
        """θ (F,) clipped to [theta_min, theta_max]."""
        ...

    def scene(self, kinematics: ArmKinematics) -> Scene:
        """Geometry to draw, with start/goal EE poses from forward kinematics."""
        ...


def theta_array(theta: Sequence[float] | Array, n_features: int, field: str = "theta") -> Array:
    """Validate a weight vector: shape (F,), finite; returns float64."""
    arr = np.asarray(theta, dtype=np.float64)
    if arr.shape != (n_features,):
        raise TaskError(f"{field} must have shape ({n_features},), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise TaskError(f"{field} contains NaN or inf: {arr.tolist()}")
    return arr


WEIGHT_FIELDS = ("theta0", "theta_star", "update_gain", "theta_min", "theta_max")
JOINT_FIELDS = ("start_q_rad", "goal_q_rad")


def check_task_fields(task: Task) -> None:
    """Shared `__post_init__` checks of every task dataclass (its weight tuples, start/goal and
    timing); raise `TaskError` naming the task, field and value."""
    name, n = task.name, len(task.feature_names)
    weights: dict[str, tuple[float, ...]] = {f: getattr(task, f) for f in WEIGHT_FIELDS}
    joints: dict[str, tuple[float, ...]] = {f: getattr(task, f) for f in JOINT_FIELDS}
    duration_s, waypoint_dt_s = task.duration_s, task.waypoint_dt_s
    for field, value in weights.items():
        if len(value) != n or not all(np.isfinite(v) for v in value):
            raise TaskError(f"task {name!r}: {field} must be {n} finite numbers, got {value}")
    if not all(lo <= hi for lo, hi in zip(weights["theta_min"], weights["theta_max"], strict=True)):
        raise TaskError(
            f"task {name!r}: theta_min {weights['theta_min']} exceeds theta_max "
            f"{weights['theta_max']}"
        )
    for field, q in joints.items():
        if len(q) != 7 or not all(np.isfinite(v) for v in q):
            raise TaskError(f"task {name!r}: {field} must be 7 finite angles (rad), got {q}")
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise TaskError(f"task {name!r}: duration_s must be > 0, got {duration_s}")
    if not (np.isfinite(waypoint_dt_s) and 0 < waypoint_dt_s <= duration_s):
        raise TaskError(
            f"task {name!r}: waypoint_dt_s must be in (0, duration_s], got {waypoint_dt_s}"
        )
    steps = duration_s / waypoint_dt_s
    if abs(steps - round(steps)) > 1e-9:
        raise TaskError(
            f"task {name!r}: duration_s {duration_s} is not a multiple of waypoint_dt_s "
            f"{waypoint_dt_s}"
        )


def n_waypoints_of(duration_s: float, waypoint_dt_s: float) -> int:
    """T / dt + 1 waypoints (start and goal included)."""
    return round(duration_s / waypoint_dt_s) + 1


def ee_pose_tuple(
    kinematics: ArmKinematics, q: tuple[float, ...]
) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
    """EE position (m) and quaternion (xyzw) in world of configuration q, as tuples."""
    pos, rot = kinematics.ee_pose(np.asarray(q, dtype=np.float64))
    quat = quat_from_matrix(rot)
    return (
        (float(pos[0]), float(pos[1]), float(pos[2])),
        (float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3])),
    )


def table_scene(
    kinematics: ArmKinematics,
    start_q_rad: tuple[float, ...],
    goal_q_rad: tuple[float, ...],
    human_center_world_m: tuple[float, float, float],
    *,
    keepout_center_world_m: tuple[float, float, float] | None = None,
    keepout_radius_m: float = 0.0,
    goal_pos_world_m: tuple[float, float, float] | None = None,
) -> Scene:
    """The `Scene` of a task on the table (z = `TABLE_HEIGHT_WORLD_M`): its start and goal EE
    poses by forward kinematics of the joint configurations (rad), the human, an optional
    keep-out disc (m) and Cartesian goal (m), world frame."""
    start_pos, start_quat = ee_pose_tuple(kinematics, start_q_rad)
    goal_pos, goal_quat = ee_pose_tuple(kinematics, goal_q_rad)
    return Scene(
        table_height_world_m=TABLE_HEIGHT_WORLD_M,
        keepout_center_world_m=keepout_center_world_m,
        keepout_radius_m=keepout_radius_m,
        human_center_world_m=human_center_world_m,
        start_ee_pos_world_m=start_pos,
        start_ee_quat_world_xyzw=start_quat,
        goal_ee_pos_world_m=goal_pos,
        goal_ee_quat_world_xyzw=goal_quat,
        goal_pos_world_m=goal_pos_world_m,
    )
