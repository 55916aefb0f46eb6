"""Collaborative tasks for the RL learners (`kind = "collaborative"`): `transport` and `reach`.

The robot's end effector moves under a Cartesian virtual impedance model (world frame, m)

    M ẍ + D ẋ = a_r + a_h,      M = 2 kg, D = 20 N·s/m (time constant M/D = 0.1 s),

with a_r the robot's and a_h the human's force (N, (3,)), integrated exactly (zero-order hold)
over the RL step dt = 0.1 s. State s = [p (3), v (3)]: EE position (m) and velocity (m/s).

Rewards per RL step: ``r_task(s, goal) = −‖p − goal‖ − time_penalty`` (time_penalty = 0.1 per
step) and the human effort ``r_human(a_h) = ‖a_h‖²`` (N²); the learners shape
r = r_task − β r_human, and θ = [1, β] with the true trade-off θ* = [1, β*].

The human's hand reference h(t): ``transport`` — the human leads the tray along a minimum-jerk
path from start to goal in `hand_duration_s`; ``reach`` — the human knows the goal and pulls
towards it (h = goal). `human_force` is the reference human, a spring-damper to the hand,
a_h = K (h − p) + B (ḣ − v), |a_h| ≤ max_human_force_N (K = 50 N/m, B = 10 N·s/m).

Task-protocol features over joint waypoints ξ (W, 7) (waypoint i at t_i = i·waypoint_dt_s from
the episode start; sums exclude the first waypoint like the study features), with x_i the EE
position of q_i:
* ``task``  Σ_{i≥1} ‖x_i − goal‖ (m)  — minus the summed r_task without its constant time term;
* ``human`` Σ_{i≥1} ‖K (h(t_i) − x_i)‖² (N²) — the summed r_human of the spring human.
So θᵀΦ is minus the episode return up to a constant. There is no efficiency term: these tasks
are for the RL learners; the joint-space optimiser is meant for the study tasks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Final, Literal

import numpy as np

from phri_data.errors import TaskError
from phri_data.robot.description import N_JOINTS
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks.base import (
    Array,
    Scene,
    check_task_fields,
    n_waypoints_of,
    table_scene,
    theta_array,
)
from phri_data.tasks.features import HUMAN_CENTER_WORLD_M, check_waypoints
from phri_data.tasks.study import study_config_rad

IMPEDANCE_MASS_KG: Final = 2.0
IMPEDANCE_DAMPING_NS_PER_M: Final = 20.0
RL_DT_S: Final = 0.1


def minimum_jerk(
    p0_m: Sequence[float] | Array, p1_m: Sequence[float] | Array, duration_s: float, t_s: Array
) -> tuple[Array, Array]:
    """Minimum-jerk motion from p0 to p1 (3,) in `duration_s`: positions and velocities (N, 3).

    x(τ) = p0 + (p1 − p0)(10τ³ − 15τ⁴ + 6τ⁵), τ = t / T clipped to [0, 1] (at rest before the
    start and after the end). t_s (N,) seconds; works for any dimension of p0/p1.
    """
    if not (np.isfinite(duration_s) and duration_s > 0):
        raise TaskError(f"minimum_jerk duration_s must be > 0, got {duration_s}")
    p0 = np.asarray(p0_m, dtype=np.float64)
    delta = np.asarray(p1_m, dtype=np.float64) - p0
    t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
    tau = np.clip(t / duration_s, 0.0, 1.0)
    shape = tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)
    rate = 30.0 * tau**2 * (1.0 - tau) ** 2 / duration_s  # d shape / dt (0 outside [0, T])
    return p0 + shape[:, None] * delta, rate[:, None] * delta


def impedance_step(
    state: Array, force_N: Array, mass_kg: float, damping_Ns_per_m: float, dt_s: float
) -> Array:
    """Exact zero-order-hold step of M ẍ + D ẋ = F: state [p, v] (..., 6), force F (..., 3)."""
    state = np.asarray(state, dtype=np.float64)
    force = np.asarray(force_N, dtype=np.float64)
    k = damping_Ns_per_m / mass_kg
    decay = np.exp(-k * dt_s)
    p, v = state[..., :3], state[..., 3:]
    v_inf = force / damping_Ns_per_m  # terminal velocity
    p_next = p + v * (1.0 - decay) / k + v_inf * (dt_s - (1.0 - decay) / k)
    v_next = decay * v + (1.0 - decay) * v_inf
    return np.concatenate([p_next, v_next], axis=-1)


def r_task(state: Array, goal_m: Sequence[float] | Array, time_penalty: float) -> float:
    """−‖p − goal‖ − time_penalty (per RL step) for state [p, v] (6,)."""
    p = np.asarray(state, dtype=np.float64)[:3]
    return -float(np.linalg.norm(p - np.asarray(goal_m, dtype=np.float64))) - time_penalty


def r_human(a_h_N: Array) -> float:
    """Human effort ‖a_h‖² (N²) of one RL step (a cost: the shaped reward subtracts β·this)."""
    a = np.asarray(a_h_N, dtype=np.float64)
    return float(a @ a)


@dataclass(frozen=True)
class CollaborativeTask:
    """A collaborative RL task (data + pure functions); positions world m, forces N."""

    name: str
    scenario: Literal["transport", "reach"]
    theta_star: tuple[float, ...]
    theta_max: tuple[float, ...]
    start_q_rad: tuple[float, ...]
    goal_q_rad: tuple[float, ...]
    start_pos_world_m: tuple[float, float, float]
    goal_pos_world_m: tuple[float, float, float]
    duration_s: float
    hand_duration_s: float
    waypoint_dt_s: float = 0.5
    rl_dt_s: float = RL_DT_S
    mass_kg: float = IMPEDANCE_MASS_KG
    damping_Ns_per_m: float = IMPEDANCE_DAMPING_NS_PER_M
    time_penalty: float = 0.1
    human_stiffness_N_per_m: float = 50.0
    human_damping_Ns_per_m: float = 10.0
    max_human_force_N: float = 30.0
    max_robot_force_N: float = 30.0
    goal_tolerance_m: float = 0.05
    feature_names: tuple[str, ...] = ("task", "human")
    theta0: tuple[float, ...] = (1.0, 0.0)
    update_gain: tuple[float, ...] = (0.0, 1e-4)
    theta_min: tuple[float, ...] = (1.0, 0.0)
    kind: Literal["collaborative"] = field(default="collaborative", init=False)
    study_task_id: None = field(default=None, init=False)

    def __post_init__(self) -> None:
        if self.feature_names != ("task", "human"):
            raise TaskError(f"task {self.name!r}: feature_names must be ('task', 'human')")
        check_task_fields(self)
        for name in (
            "hand_duration_s",
            "rl_dt_s",
            "mass_kg",
            "damping_Ns_per_m",
            "human_stiffness_N_per_m",
            "max_human_force_N",
            "max_robot_force_N",
            "goal_tolerance_m",
        ):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise TaskError(f"task {self.name!r}: {name} must be > 0, got {value}")

    # ---- Task protocol -------------------------------------------------------------------

    @property
    def n_waypoints(self) -> int:
        """T / waypoint_dt_s + 1."""
        return n_waypoints_of(self.duration_s, self.waypoint_dt_s)

    def waypoint_times_s(self) -> Array:
        """(W,) seconds from the episode start."""
        return np.arange(self.n_waypoints, dtype=np.float64) * self.waypoint_dt_s

    def features(self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0) -> Array:
        """Φ = [task (m), human (N²)] of joint waypoints xi (W, 7); smoothing is ignored."""
        return self.features_and_gradients(xi, kinematics)[0]

    def features_and_gradients(
        self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0
    ) -> tuple[Array, Array]:
        """Φ (2,) and ∂Φ/∂ξ (2, W, 7); the task term's gradient is taken as 0 at the goal."""
        xi = check_waypoints(xi)
        w = len(xi)
        pos, _, jac = kinematics.ee_poses_and_jacobians(xi[1:])
        to_goal = pos - np.asarray(self.goal_pos_world_m)
        dist = np.linalg.norm(to_goal, axis=1)
        hand, _ = self.hand_reference(np.arange(1, w, dtype=np.float64) * self.waypoint_dt_s)
        k2 = self.human_stiffness_N_per_m**2
        lag = hand - pos
        grads = np.zeros((2, w, N_JOINTS))
        unit = to_goal / np.where(dist > 0.0, dist, np.inf)[:, None]
        grads[0, 1:] = np.einsum("nk,nkj->nj", unit, jac[:, :3, :])
        grads[1, 1:] = -2.0 * k2 * np.einsum("nk,nkj->nj", lag, jac[:, :3, :])
        return np.array([np.sum(dist), k2 * np.sum(lag * lag)]), grads

    def cost(self, theta: Sequence[float] | Array, xi: Array, kinematics: ArmKinematics) -> float:
        """θᵀΦ(ξ)."""
        th = theta_array(theta, 2)
        return float(th @ self.features(xi, kinematics))

    def clip_theta(self, theta: Sequence[float] | Array) -> Array:
        """θ clipped to [theta_min, theta_max]."""
        th = theta_array(theta, 2)
        return np.clip(th, self.theta_min, self.theta_max).astype(np.float64)

    def scene(self, kinematics: ArmKinematics) -> Scene:
        """Table plane, the human, start/goal EE poses and the Cartesian goal."""
        return table_scene(
            kinematics,
            self.start_q_rad,
            self.goal_q_rad,
            HUMAN_CENTER_WORLD_M,
            goal_pos_world_m=self.goal_pos_world_m,
        )

    # ---- RL model --------------------------------------------------------------------------

    @property
    def n_steps(self) -> int:
        """RL steps per episode, duration_s / rl_dt_s."""
        return round(self.duration_s / self.rl_dt_s)

    def initial_state(self) -> Array:
        """[start position, zero velocity] (6,)."""
        return np.concatenate([np.asarray(self.start_pos_world_m), np.zeros(3)])

    def hand_reference(self, t_s: Array) -> tuple[Array, Array]:
        """The human's hand target positions and velocities (N, 3) at episode times t_s (N,)."""
        t = np.atleast_1d(np.asarray(t_s, dtype=np.float64))
        if self.scenario == "transport":
            return minimum_jerk(
                self.start_pos_world_m, self.goal_pos_world_m, self.hand_duration_s, t
            )
        goal = np.broadcast_to(np.asarray(self.goal_pos_world_m), (len(t), 3)).copy()
        return goal, np.zeros((len(t), 3))

    def human_force(self, state: Array, t_s: float) -> Array:
        """Reference human a_h (3,) N: spring-damper to the hand, norm ≤ max_human_force_N."""
        s = self._state(state)
        hand, hand_vel = self.hand_reference(np.array([t_s], dtype=np.float64))
        force: Array = self.human_stiffness_N_per_m * (hand[0] - s[:3])
        force = force + self.human_damping_Ns_per_m * (hand_vel[0] - s[3:])
        norm = float(np.linalg.norm(force))
        if norm > self.max_human_force_N:
            force = force * (self.max_human_force_N / norm)
        return force

    def step(self, state: Array, a_r_N: Array, a_h_N: Array) -> Array:
        """Next state (6,) after one RL step with robot and human forces (3,) N held constant."""
        force = np.asarray(a_r_N, dtype=np.float64) + np.asarray(a_h_N, dtype=np.float64)
        if force.shape != (3,) or not np.all(np.isfinite(force)):
            raise TaskError(f"a_r_N + a_h_N must be finite forces of shape (3,), got {force}")
        return impedance_step(
            self._state(state), force, self.mass_kg, self.damping_Ns_per_m, self.rl_dt_s
        )

    def r_task(self, state: Array, goal_m: Sequence[float] | Array | None = None) -> float:
        """−‖p − goal‖ − time_penalty; goal defaults to the task's."""
        goal = self.goal_pos_world_m if goal_m is None else goal_m
        return r_task(self._state(state), goal, self.time_penalty)

    def r_human(self, a_h_N: Array) -> float:
        """‖a_h‖² (N²)."""
        return r_human(a_h_N)

    def goal_reached(self, state: Array) -> bool:
        """‖p − goal‖ ≤ goal_tolerance_m."""
        p = self._state(state)[:3]
        return bool(np.linalg.norm(p - np.asarray(self.goal_pos_world_m)) <= self.goal_tolerance_m)

    def _state(self, state: Array) -> Array:
        s = np.asarray(state, dtype=np.float64)
        if s.shape != (6,) or not np.all(np.isfinite(s)):
            raise TaskError(f"state must be finite [p (3), v (3)] of shape (6,), got {s.shape}")
        return s


TRANSPORT: Final = CollaborativeTask(
    name="transport",
    scenario="transport",
    theta_star=(1.0, 0.01),
    theta_max=(1.0, 0.02),
    start_q_rad=study_config_rad("pick_basic"),
    goal_q_rad=study_config_rad("place_lower"),
    start_pos_world_m=(-0.114, -0.578, 0.565),
    goal_pos_world_m=(-0.582, 0.330, 0.106),
    duration_s=10.0,
    hand_duration_s=8.0,
)
"""Carry a tray from above pick_basic to place_lower; the human leads (min-jerk, 8 s)."""

REACH: Final = CollaborativeTask(
    name="reach",
    scenario="reach",
    theta_star=(1.0, 0.005),
    theta_max=(1.0, 0.01),
    start_q_rad=study_config_rad("pick_shelf"),
    goal_q_rad=study_config_rad("place_higher"),
    start_pos_world_m=(0.400, -0.009, 0.736),
    goal_pos_world_m=(-0.571, 0.322, 0.250),
    duration_s=8.0,
    hand_duration_s=8.0,
)
"""Reach from above the shelf to place_higher, a goal only the human knows."""

COLLABORATIVE_TASKS: Final = (TRANSPORT, REACH)
