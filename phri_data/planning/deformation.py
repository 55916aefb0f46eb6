"""Trajectory deformation by a physical correction (Bajcsy et al., CoRL 2017; Losey & O'Malley).

A correction u_H (the human's joint torque, (7,) N·m) deforms the next n waypoints of the
robot's plan ξ_R (W, 7) rad:

    ξ_H = ξ_R + μ H u_H,   H = √n R⁻¹ e₁ / ‖R⁻¹ e₁‖,   R = AᵀA,

with A the (n+2)×n second-difference (finite-difference acceleration) matrix: column k holds
(1, −2, 1) in rows k, k+1, k+2. H is the minimum-acceleration shape of a unit push at the first
waypoint, scaled so that ‖H‖ = √n. Waypoint ``start_index + k`` (k < n) moves by μ H[k] u_H;
every other waypoint is unchanged. The window is truncated at the goal: the last waypoint never
moves (nor does waypoint 0, the current start), and H is not renormalised after truncation.

μ: `DEFAULT_MU_RAD_PER_NM` = 0.01 rad/(N·m). The study code (``Planner.alpha``) used a step of
magnitude 0.01 with a negative sign, applied to the torques as the Jaco reported them; here
u_H is the torque the human applies (τ_H = Jᵀ F_H, docs/simulation.md), so a push moves the
plan along u_H and μ is positive. To replay the study's own ``force/`` logs with the study's
sign, use `STUDY_LOG_MU_RAD_PER_NM` = −0.01.
"""

from __future__ import annotations

from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import PlanningError
from phri_data.robot.description import N_JOINTS

Array = NDArray[np.float64]

DEFAULT_N_WAYPOINTS: Final = 5
"""Deformation window n (study value)."""
DEFAULT_MU_RAD_PER_NM: Final = 0.01
"""Deformation step μ (rad per N·m) for τ_H = Jᵀ F_H (the torque the human applies)."""
STUDY_LOG_MU_RAD_PER_NM: Final = -0.01
"""The study code's step, for torques in the sign convention of its ``force/`` logs."""


def second_difference_matrix(n: int = DEFAULT_N_WAYPOINTS) -> Array:
    """A (n+2, n): finite-difference acceleration of n free waypoints between fixed ends."""
    _check_n(n)
    a = np.zeros((n + 2, n))
    for k in range(n):
        a[k, k], a[k + 1, k], a[k + 2, k] = 1.0, -2.0, 1.0
    return a


def deformation_vector(n: int = DEFAULT_N_WAYPOINTS) -> Array:
    """H (n,) = √n R⁻¹e₁ / ‖R⁻¹e₁‖ with R = AᵀA; ‖H‖ = √n, all entries positive."""
    a = second_difference_matrix(n)
    r = a.T @ a
    e1 = np.zeros(n)
    e1[0] = 1.0
    h = np.linalg.solve(r, e1)
    return np.asarray(np.sqrt(n) * h / np.linalg.norm(h), dtype=np.float64)


def deformation_displacement(
    n_waypoints: int,
    tau_h_Nm: Array,
    start_index: int,
    mu: float = DEFAULT_MU_RAD_PER_NM,
    n: int = DEFAULT_N_WAYPOINTS,
) -> Array:
    """ξ_H − ξ_R (n_waypoints, 7) rad: μ H[k] u_H on waypoint start_index + k, else 0.

    start_index ≥ 1 (waypoint 0 is the current start); rows at or past the goal (index
    n_waypoints − 1) are dropped, so a window starting there displaces nothing.
    """
    if (
        isinstance(n_waypoints, bool)
        or not isinstance(n_waypoints, int | np.integer)
        or n_waypoints < 2
    ):
        raise PlanningError(f"n_waypoints must be an integer >= 2, got {n_waypoints!r}")
    if isinstance(start_index, bool) or not isinstance(start_index, int | np.integer):
        raise PlanningError(f"start_index must be an integer, got {start_index!r}")
    if start_index < 1:
        raise PlanningError(
            f"start_index must be >= 1 (waypoint 0 is the start), got {start_index}"
        )
    tau = np.asarray(tau_h_Nm, dtype=np.float64)
    if tau.shape != (N_JOINTS,) or not np.all(np.isfinite(tau)):
        raise PlanningError(f"tau_h_Nm must be 7 finite joint torques (N·m), got {tau}")
    if not np.isfinite(mu):
        raise PlanningError(f"mu must be finite, got {mu}")
    h = deformation_vector(n)
    out = np.zeros((n_waypoints, N_JOINTS))
    stop = min(int(start_index) + n, n_waypoints - 1)  # the goal never moves
    count = max(stop - int(start_index), 0)
    out[start_index:stop] = mu * h[:count, None] * tau[None, :]
    return out


def deform(
    waypoints_rad: Array,
    tau_h_Nm: Array,
    start_index: int,
    mu: float = DEFAULT_MU_RAD_PER_NM,
    n: int = DEFAULT_N_WAYPOINTS,
) -> Array:
    """ξ_H (W, 7) = ξ_R + μ H u_H over waypoints start_index .. start_index + n − 1 (a copy)."""
    xi = np.asarray(waypoints_rad, dtype=np.float64)
    if xi.ndim != 2 or xi.shape[1] != N_JOINTS or xi.shape[0] < 2:
        raise PlanningError(f"waypoints_rad must have shape (W >= 2, 7), got {xi.shape}")
    if not np.all(np.isfinite(xi)):
        raise PlanningError("waypoints_rad contains NaN or inf")
    return xi + deformation_displacement(len(xi), tau_h_Nm, start_index, mu, n)


def _check_n(n: int) -> None:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 1:
        raise PlanningError(f"deformation window n must be an integer >= 1, got {n!r}")
