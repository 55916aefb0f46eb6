"""Metric definitions (docs/metrics.md), as pure functions over arrays.

Column names are fixed (`METRIC_COLUMNS`) so that the recorder's `sessions.parquet`, the
evaluator's `metrics.parquet` and every report agree.

Definitions (cost form: the planner minimises θᵀΦ):
* effort_l2_Nm   = Σ over interaction samples of ‖τ_H‖₂ (N·m), as in the study code;
* effort_abs_Nm  = Σ over interaction samples of Σ_j |τ_H,j| (N·m), the study's other norm;
* effort_force_Ns = ∫ ‖F_H‖ dt over the whole session (N·s);
* interaction_time_s = number of interaction samples × sample period (s);
* task_cost / efficiency_cost = the task feature / efficiency feature of the executed trajectory
  sampled on the task's waypoint grid;
* regret = θ*ᵀΦ(ξ_exec) − θ*ᵀΦ(ξ*), ξ* the optimal plan under θ*;
* final_regret = θ*ᵀΦ(ξ(θ̂_final)) − θ*ᵀΦ(ξ*), the plan from the final estimate;
* theta_angle_rad = angle(θ̂, θ*); theta_l2 = ‖θ̂ − θ*‖₂;
* weight_path = Σ_k ‖θ̂_k − θ̂_{k−1}‖₂ over the estimate history;
* undo_count = number of (update, feature) pairs where the weight moved away from θ*;
* episode_return = −θ*ᵀΦ(ξ_exec), the return the person's true objective gives the executed
  motion (collaborative tasks: minus the summed distance and human-effort costs, the episode
  return up to its constant time penalty), the quantity a learning curve over episodes plots;
* final_distance = ‖p_end − p_goal‖ / ‖p_start − p_goal‖, the end effector's distance to the
  goal position (world, m) at the end of the session over that at its start (0: reached; null
  when the start is within 1 cm of the goal, e.g. a task that ends at home).
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

METRIC_COLUMNS: Final = (
    "effort_l2_Nm",
    "effort_abs_Nm",
    "effort_force_Ns",
    "interaction_time_s",
    "n_corrections",
    "task_cost",
    "efficiency_cost",
    "regret",
    "final_regret",
    "theta_angle_rad",
    "theta_l2",
    "weight_path",
    "undo_count",
    "episode_return",
    "final_distance",
)
"""Metric column names, in report order (docs/metrics.md)."""

KEY_COLUMNS: Final = ("session_id", "learner", "task", "mode")

GOAL_TOLERANCE_M: Final = 0.01
"""Start-to-goal distance (m) below which `final_distance` is undefined (this toolkit's choice:
1 cm, well below the tasks' start-goal distances of 0.3–0.7 m)."""


def effort_l2_Nm(tau_samples_Nm: Array) -> float:
    """Σ_s ‖τ_s‖₂ over interaction samples (S, 7) N·m."""
    tau = np.asarray(tau_samples_Nm, dtype=np.float64).reshape(-1, 7)
    return float(np.linalg.norm(tau, axis=1).sum())


def effort_abs_Nm(tau_samples_Nm: Array) -> float:
    """Σ_s Σ_j |τ_s,j| over interaction samples (S, 7) N·m."""
    return float(np.abs(np.asarray(tau_samples_Nm, dtype=np.float64)).sum())


def effort_force_Ns(force_N: Array, dt_s: float) -> float:
    """∫ ‖F‖ dt for forces (N, 3) N sampled every dt_s seconds."""
    return float(np.linalg.norm(np.asarray(force_N, dtype=np.float64), axis=1).sum() * dt_s)


def interaction_time_s(n_interaction_samples: int, sample_period_s: float) -> float:
    """Number of interaction samples × their period (s)."""
    return float(n_interaction_samples) * sample_period_s


def count_corrections(interacting: NDArray[np.bool_]) -> int:
    """Number of contiguous runs of True in a per-sample interaction flag (S,)."""
    flags = np.asarray(interacting, dtype=bool)
    if flags.size == 0:
        return 0
    return int(flags[0]) + int(np.count_nonzero(flags[1:] & ~flags[:-1]))


def regret(theta_star: Array, phi_executed: Array, phi_optimal: Array) -> float:
    """θ*ᵀΦ(ξ_exec) − θ*ᵀΦ(ξ*) (cost form; ≥ 0 up to optimiser tolerance)."""
    return float(np.dot(theta_star, phi_executed) - np.dot(theta_star, phi_optimal))


def theta_angle_rad(theta_hat: Array, theta_star: Array) -> float:
    """Angle between θ̂ and θ* (rad); π/2 if either is zero."""
    a = np.asarray(theta_hat, dtype=np.float64)
    b = np.asarray(theta_star, dtype=np.float64)
    denom = float(np.linalg.norm(a) * np.linalg.norm(b))
    if denom == 0.0:
        return float(np.pi / 2)
    return float(np.arccos(np.clip(np.dot(a, b) / denom, -1.0, 1.0)))


def theta_l2(theta_hat: Array, theta_star: Array) -> float:
    """‖θ̂ − θ*‖₂."""
    return float(np.linalg.norm(np.asarray(theta_hat) - np.asarray(theta_star)))


def weight_path(theta_history: Array) -> float:
    """Σ_k ‖θ_k − θ_{k−1}‖₂ over an estimate history (K, F)."""
    hist = np.asarray(theta_history, dtype=np.float64)
    if hist.shape[0] < 2:
        return 0.0
    return float(np.linalg.norm(np.diff(hist, axis=0), axis=1).sum())


def undo_count(theta_history: Array, theta_star: Array) -> int:
    """Number of (update, feature) pairs in a history (K, F) that moved a weight away from θ*."""
    hist = np.asarray(theta_history, dtype=np.float64)
    if hist.shape[0] < 2:
        return 0
    dist = np.abs(hist - np.asarray(theta_star, dtype=np.float64))
    return int(np.count_nonzero(dist[1:] > dist[:-1] + 1e-12))


def episode_return(theta_star: Array, phi_executed: Array) -> float:
    """−θ*ᵀΦ(ξ_exec) for θ*, Φ (F,) in cost form."""
    return -float(np.dot(theta_star, phi_executed))


def final_distance(start_m: Array, end_m: Array, goal_m: Array) -> float | None:
    """‖end − goal‖ / ‖start − goal‖ of EE positions (3,) m; None when the start is within
    `GOAL_TOLERANCE_M` of the goal (a task that ends where it starts: no distance to cover)."""
    start, end, goal = (np.asarray(v, dtype=np.float64) for v in (start_m, end_m, goal_m))
    initial = float(np.linalg.norm(start - goal))
    if initial < GOAL_TOLERANCE_M:
        return None
    return float(np.linalg.norm(end - goal)) / initial
