"""Trajectory features Φ(ξ) of the CoRL 2017 / HRI 2018 studies and their analytic gradients.

A trajectory ξ is an array of W joint waypoints, shape (W, 7), in URDF joint angles (rad; study
logs need `phri_data.robot.description.study_to_urdf` first). Every feature is a sum over the
waypoints **excluding the first**, exactly as the study code (`featurize`) sums them:

* ``efficiency``  Σ_{i≥1} ‖q_i − q_{i−1}‖²  (rad²);
* ``cup``         Σ_{i≥1} |x_i,x| + |x_i,y|, x_i the EE (link 7) x-axis in world: the study's
  ``sum(abs(T[:2, :3] @ [1, 0, 0]))`` (0 when the cup, held along the x-axis, is upright);
* ``table``       Σ_{i≥1} z_i, the EE height in world (m);
* ``laptop`` / ``human`` (keep-out features) Σ_{i≥1} Σ_{s=1..4} max(0, r − ‖xy(q_{i,s}) − c‖)
  with q_{i,s} = q_{i−1} + (s/4)(q_i − q_{i−1}), r = 0.4 m and c the keep-out centre (m).

Gradients are with respect to every waypoint, shape (W, 7) per feature (rad⁻¹ units of the
feature), built from the EE Jacobian (`ArmKinematics.ee_poses_and_jacobians`, pinocchio's
LOCAL_WORLD_ALIGNED form): the table feature uses the z row of the linear part, the keep-out
features its x/y rows, and the cup feature the derivative of the EE x-axis, ∂x/∂q_j = ω_j × x
with ω_j the angular Jacobian column (world axes). |·| and max(0, ·) are differentiated almost
everywhere (sign(0) = 0, the hinge is inactive at exactly r).

Smoothing (for the trajectory optimiser only): with ``smoothing = δ > 0`` |a| and max(0, u)
are replaced by their C¹ Huber forms — a²/(2δ) for |a| < δ, |a| − δ/2 beyond; u²/(2δ) for
0 < u < δ, u − δ/2 beyond — each term lower than the exact one by at most δ/2.
δ is in the feature's own unit (1 for the cup axis components, m for the keep-out distance).
``smoothing = 0`` (the default everywhere) gives the exact study features.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import TaskError
from phri_data.robot.description import N_JOINTS
from phri_data.robot.kinematics import ArmKinematics

Array = NDArray[np.float64]

LAPTOP_CENTER_WORLD_M: Final = (-1.3858 / 2.0 - 0.1, -0.1, 0.0)
"""Laptop centre in world (m), from the study code (``OBS_CENTER``)."""
HUMAN_CENTER_WORLD_M: Final = (0.0, 0.2, 0.0)
"""Human (familiarisation task) centre in world (m), from the study code (``HUMAN_CENTER``)."""
KEEPOUT_RADIUS_M: Final = 0.4
"""Radius (m) of the xy keep-out disc of the laptop and human features (study value)."""
KEEPOUT_SUBSTEPS: Final = 4
"""Sub-steps per waypoint interval of the keep-out features (fractions 1/4, 2/4, 3/4, 1)."""

_FRAC = np.arange(1, KEEPOUT_SUBSTEPS + 1) / KEEPOUT_SUBSTEPS
_FRAC.setflags(write=False)

KINEMATIC_FEATURES: Final = ("cup", "table", "laptop", "human")
KEEPOUT_FEATURES: Final = ("laptop", "human")
FEATURE_NAMES: Final = ("efficiency", *KINEMATIC_FEATURES)


def check_waypoints(xi: Array, field: str = "xi") -> Array:
    """Validate joint waypoints: (W, 7) with W ≥ 2, finite; returns them as float64."""
    arr = np.asarray(xi, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != N_JOINTS or arr.shape[0] < 2:
        raise TaskError(f"{field} must be joint waypoints of shape (W >= 2, 7), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise TaskError(f"{field} contains NaN or inf")
    return arr


def efficiency(xi: Array) -> tuple[float, Array]:
    """Σ_{i≥1} ‖q_i − q_{i−1}‖² (rad²) and its gradient (W, 7)."""
    d = np.diff(xi, axis=0)
    grad = np.zeros_like(xi)
    grad[1:] = 2.0 * d
    grad[:-1] -= grad[1:]
    return float(np.vdot(d, d)), grad


def smooth_abs(a: Array, delta: float) -> tuple[Array, Array]:
    """|a| (delta = 0) or its Huber form of width delta, and the derivative, elementwise."""
    if delta <= 0.0:
        return np.abs(a), np.sign(a)
    slope = np.clip(a / delta, -1.0, 1.0)
    return slope * (a - (0.5 * delta) * slope), slope  # a²/2δ inside, |a| − δ/2 outside


def smooth_hinge(u: Array, delta: float) -> tuple[Array, Array]:
    """max(0, u) (delta = 0) or its Huber form of width delta, and the derivative."""
    if delta <= 0.0:
        return np.maximum(u, 0.0), (u > 0.0).astype(np.float64)
    slope = np.clip(u / delta, 0.0, 1.0)
    return slope * (u - (0.5 * delta) * slope), slope  # 0, u²/2δ, u − δ/2


def table_terms(pos: Array, jac: Array) -> tuple[float, Array]:
    """Σ z over the given configurations and dz/dq per configuration, (N, 7)."""
    return float(np.sum(pos[:, 2])), jac[:, 2, :]


def cup_terms(rot: Array, jac: Array, smoothing: float = 0.0) -> tuple[float, Array]:
    """Σ |x_x| + |x_y| of the EE x-axis over the configurations, and the per-configuration
    gradient (N, 7), using ∂x/∂q_j = ω_j × x (ω_j = angular Jacobian column, world axes)."""
    x = rot[:, :, 0]  # (N, 3) EE x-axis in world
    w = jac[:, 3:, :]  # (N, 3, 7)
    dx_x = w[:, 1, :] * x[:, 2, None] - w[:, 2, :] * x[:, 1, None]  # (ω × x)_x
    dx_y = w[:, 2, :] * x[:, 0, None] - w[:, 0, :] * x[:, 2, None]  # (ω × x)_y
    value, slope = smooth_abs(x[:, :2], smoothing)
    return float(np.sum(value)), slope[:, 0, None] * dx_x + slope[:, 1, None] * dx_y


def keepout_terms(
    pos: Array, jac: Array, center_m: Sequence[float], radius_m: float, smoothing: float = 0.0
) -> tuple[float, Array]:
    """Σ max(0, r − ‖xy − c‖) over the configurations and its gradient per configuration (N, 7).

    The gradient of the distance, (xy − c)/‖xy − c‖ · J_xy, is taken as 0 at the centre.
    """
    d = pos[:, :2] - np.asarray(center_m, dtype=np.float64)[:2]
    dist = np.hypot(d[:, 0], d[:, 1])
    value, slope = smooth_hinge(radius_m - dist, smoothing)
    scale = slope / np.where(dist > 0.0, dist, np.inf)  # (N,)
    grad = np.einsum("nk,nkj->nj", d * -scale[:, None], jac[:, :2, :])
    return float(np.sum(value)), grad


def substep_configs(xi: Array) -> Array:
    """Keep-out sample configurations (W−1, 4, 7): q_{i−1} + (s/4)(q_i − q_{i−1}), s = 1..4."""
    d = np.diff(xi, axis=0)
    return xi[:-1, None, :] + _FRAC[None, :, None] * d[:, None, :]


def scatter_substeps(grad_sub: Array, n_waypoints: int) -> Array:
    """Chain rule from sub-step gradients (W−1, 4, 7) to waypoint gradients (W, 7)."""
    grad = np.zeros((n_waypoints, N_JOINTS))
    total = grad_sub.sum(axis=1)
    to_next = _FRAC @ grad_sub  # Σ_s (s/4) g_s → q_i
    grad[1:] = to_next
    grad[:-1] += total - to_next  # Σ_s (1 − s/4) g_s → q_{i−1}
    return grad


def _kinematic_configs(names: Sequence[str], xi: Array) -> tuple[Array, NDArray[np.intp]] | None:
    """Configurations (N, 7) any kinematic feature needs, and where waypoints 1..W−1 are in them.

    Waypoints 1..W−1 are also the s = 4 keep-out sub-steps, so with a keep-out feature the
    configurations are the (W−1)·4 sub-steps, otherwise just waypoints 1..W−1. None when no
    feature needs kinematics.
    """
    if not any(n in KINEMATIC_FEATURES for n in names):
        return None
    if not any(n in KEEPOUT_FEATURES for n in names):
        return xi[1:], np.arange(len(xi) - 1, dtype=np.intp)
    at_wp = np.arange(len(xi) - 1, dtype=np.intp) * KEEPOUT_SUBSTEPS + (KEEPOUT_SUBSTEPS - 1)
    return substep_configs(xi).reshape(-1, N_JOINTS), at_wp


def _prepare(names: Sequence[str], xi: Array, smoothing: float) -> Array:
    xi = check_waypoints(xi)
    unknown = [n for n in names if n not in FEATURE_NAMES]
    if unknown:
        raise TaskError(f"unknown feature {unknown[0]!r}; valid: {', '.join(FEATURE_NAMES)}")
    if not (np.isfinite(smoothing) and smoothing >= 0.0):
        raise TaskError(f"smoothing must be a finite number >= 0, got {smoothing}")
    return xi


def evaluate(
    names: Sequence[str],
    xi: Array,
    kinematics: ArmKinematics,
    *,
    laptop_center_m: Sequence[float] = LAPTOP_CENTER_WORLD_M,
    human_center_m: Sequence[float] = HUMAN_CENTER_WORLD_M,
    keepout_radius_m: float = KEEPOUT_RADIUS_M,
    smoothing: float = 0.0,
) -> Array:
    """Features (F,) named by `names` over waypoints xi (W, 7); forward kinematics only."""
    xi = _prepare(names, xi, smoothing)
    values = np.zeros(len(names))
    kin_configs = _kinematic_configs(names, xi)
    pos = rot = np.empty((0, 3, 3))
    at_wp: NDArray[np.intp] = np.empty((0,), dtype=np.intp)
    if kin_configs is not None:
        pos, rot = kinematics.ee_poses_batched(kin_configs[0])
        at_wp = kin_configs[1]
    for k, name in enumerate(names):
        if name == "efficiency":
            values[k] = float(np.sum(np.diff(xi, axis=0) ** 2))
        elif name == "cup":
            values[k] = float(np.sum(smooth_abs(rot[at_wp, :2, 0], smoothing)[0]))
        elif name == "table":
            values[k] = float(np.sum(pos[at_wp, 2]))
        else:
            center = np.asarray(laptop_center_m if name == "laptop" else human_center_m)
            dist = np.linalg.norm(pos[:, :2] - center[:2], axis=1)
            values[k] = float(np.sum(smooth_hinge(keepout_radius_m - dist, smoothing)[0]))
    return values


def evaluate_with_gradients(
    names: Sequence[str],
    xi: Array,
    kinematics: ArmKinematics,
    *,
    laptop_center_m: Sequence[float] = LAPTOP_CENTER_WORLD_M,
    human_center_m: Sequence[float] = HUMAN_CENTER_WORLD_M,
    keepout_radius_m: float = KEEPOUT_RADIUS_M,
    smoothing: float = 0.0,
) -> tuple[Array, Array]:
    """Features (F,) and their gradients (F, W, 7), from one batch of FK + Jacobians."""
    xi = _prepare(names, xi, smoothing)
    w = len(xi)
    values = np.zeros(len(names))
    grads = np.zeros((len(names), w, N_JOINTS))
    kin_configs = _kinematic_configs(names, xi)
    pos = rot = jac = np.empty((0, 3, 3))
    at_wp: NDArray[np.intp] = np.empty((0,), dtype=np.intp)
    if kin_configs is not None:
        pos, rot, jac = kinematics.ee_poses_and_jacobians(kin_configs[0])
        at_wp = kin_configs[1]
    for k, name in enumerate(names):
        if name == "efficiency":
            values[k], grads[k] = efficiency(xi)
        elif name == "cup":
            values[k], grads[k, 1:] = cup_terms(rot[at_wp], jac[at_wp], smoothing)
        elif name == "table":
            values[k], grads[k, 1:] = table_terms(pos[at_wp], jac[at_wp])
        else:
            center = laptop_center_m if name == "laptop" else human_center_m
            value, g = keepout_terms(pos, jac, center, keepout_radius_m, smoothing)
            values[k] = value
            grads[k] = scatter_substeps(g.reshape(w - 1, KEEPOUT_SUBSTEPS, N_JOINTS), w)
    return values, grads


def speed_weighted_keepout(
    xi: Array,
    kinematics: ArmKinematics,
    center_m: Sequence[float],
    radius_m: float = KEEPOUT_RADIUS_M,
    smoothing: float = 0.0,
) -> tuple[float, Array]:
    """The CoRL 2017 planner's keep-out *cost* Σ_{i≥1} v_i ‖q_i − q_{i−1}‖ and its gradient (W, 7).

    v_i = Σ_{s=1..4} max(0, r − ‖xy(q_{i,s}) − c‖) is the keep-out feature of interval i (the
    sub-steps of `substep_configs`); the study's TrajOpt cost multiplied it by the joint-space
    length of the interval (``laptop_cost`` / ``human_cost`` in ``src/trajopt_planner.py``,
    branch ``master``, lines 240-249 and 286-295: ``feature*self.weights*norm(curr - prev)``).
    xi (W, 7) URDF rad; centre (m, world); r (m); smoothing: Huber width as in `evaluate`.
    ‖·‖ is differentiated as Δ/‖Δ‖ (0 for a zero-length interval).
    """
    xi = _prepare(("efficiency",), xi, smoothing)
    configs = substep_configs(xi).reshape(-1, N_JOINTS)
    pos, _, jac = kinematics.ee_poses_and_jacobians(configs)
    return speed_weighted_keepout_terms(xi, pos, jac, center_m, radius_m, smoothing)


def speed_weighted_keepout_terms(
    xi: Array,
    pos: Array,
    jac: Array,
    center_m: Sequence[float],
    radius_m: float = KEEPOUT_RADIUS_M,
    smoothing: float = 0.0,
) -> tuple[float, Array]:
    """`speed_weighted_keepout` from the EE positions (N, 3) and Jacobians (N, 6, 7) of
    ``substep_configs(xi)`` ((W−1)·4 configurations, in that order), already computed (e.g.
    for other features of the same ξ (W, 7), checked)."""
    w = len(xi)
    d = pos[:, :2] - np.asarray(center_m, dtype=np.float64)[:2]
    dist = np.hypot(d[:, 0], d[:, 1])
    value, slope = smooth_hinge(radius_m - dist, smoothing)
    scale = slope / np.where(dist > 0.0, dist, np.inf)
    grad_cfg = np.einsum("nk,nkj->nj", d * -scale[:, None], jac[:, :2, :])
    v = value.reshape(w - 1, KEEPOUT_SUBSTEPS).sum(axis=1)  # (W−1,) per interval
    delta = np.diff(xi, axis=0)
    length = np.linalg.norm(delta, axis=1)
    unit = delta / np.where(length > 0.0, length, np.inf)[:, None]
    grad_sub = grad_cfg.reshape(w - 1, KEEPOUT_SUBSTEPS, N_JOINTS) * length[:, None, None]
    grad = scatter_substeps(grad_sub, w)
    grad[1:] += v[:, None] * unit
    grad[:-1] -= v[:, None] * unit
    return float(v @ length), grad


@dataclass(frozen=True)
class PoseCost:
    """θᵀφ(x) of single EE poses: the per-waypoint terms of the kinematic features above at one
    pose, weighted by θ (cost form: lower is better). ``efficiency`` is a property of motion,
    not of a pose, and adds 0; the keep-out terms take the pose's own xy (no sub-steps).

    `names` and `theta` are a task's feature names and weights (F,); call with positions (N, 3)
    m and quaternions (N, 4) xyzw, world frame; returns (N,)."""

    names: tuple[str, ...]
    theta: tuple[float, ...]
    laptop_center_m: tuple[float, ...] = LAPTOP_CENTER_WORLD_M
    human_center_m: tuple[float, ...] = HUMAN_CENTER_WORLD_M
    keepout_radius_m: float = KEEPOUT_RADIUS_M

    def __post_init__(self) -> None:
        unknown = [n for n in self.names if n not in FEATURE_NAMES]
        if unknown or len(self.names) != len(self.theta):
            raise TaskError(f"PoseCost: features {self.names} do not match weights {self.theta}")

    def __call__(self, pos: Array, quat_xyzw: Array) -> Array:
        out = np.zeros(pos.shape[0])
        for name, weight in zip(self.names, self.theta, strict=True):
            if name == "efficiency" or weight == 0.0:
                continue
            if name == "cup":
                x, y, z, w = quat_xyzw.T  # EE x-axis in world: first column of R(q)
                term = np.abs(1.0 - 2.0 * (y * y + z * z)) + np.abs(2.0 * (x * y + w * z))
            elif name == "table":
                term = pos[:, 2]
            else:
                center = self.laptop_center_m if name == "laptop" else self.human_center_m
                dist = np.hypot(pos[:, 0] - center[0], pos[:, 1] - center[1])
                term = np.maximum(self.keepout_radius_m - dist, 0.0)
            out += weight * term
        return out
