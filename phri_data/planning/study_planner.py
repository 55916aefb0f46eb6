"""The CoRL 2017 study robot's planner: a coarse TrajOpt-like plan, upsampled every 0.5 s.

Every number is from ``abajcsy/iact_control``, branch ``master`` (the CoRL 2017 study code);
``trajopt_planner.py`` and ``pid_trajopt.py`` are under ``src/``:

* the plan has `STUDY_PLAN_WAYPOINTS` = 4 waypoints (``self.num_waypts_plan = 4``,
  trajopt_planner.py line 358): the fixed start, 2 free waypoints and the goal (TrajOpt's
  ``joint`` constraint on the last step, lines 378-383; the first step is the robot's start);
* it always runs from the task's fixed start at t = 0 to the goal at T = 15 s
  (``self.planner.replan(self.start, self.goal, self.weights, 0.0, self.T, 0.5)``,
  pid_trajopt.py lines 122, 151 and 306), whatever the arm's measured state;
* it is warm-started from the previous 4-waypoint plan (``init_waypts = self.waypts_plan``,
  line 364), the straight line in joint space the first time (lines 360-362);
* the cost is TrajOpt's ``joint_vel`` Σ‖q_t − q_{t−1}‖² with coefficient 1 (lines 372-376),
  plus, for t = 1..3, w·φ(q_t) for the cup and table features (``coffee_cost``,
  ``table_cost``, lines 171-203, 393-399) and w·v_t·‖q_t − q_{t−1}‖ for the keep-out features
  (``laptop_cost`` / ``human_cost``, lines 240-249 and 286-295; v_t the interval's keep-out
  feature, `phri_data.tasks.features.speed_weighted_keepout`);
* the EE stays above the table on the interior waypoints (``table_constraint``, lines 306-319,
  404-405): the `TrajectoryOptimizer` height floor (penalty form);
* the plan is upsampled by linear interpolation to a waypoint every `STUDY_STEP_S` = 0.5 s,
  ``ceil(T / 0.5) + 1`` = 31 waypoints (``upsample``, lines 501-527); that upsampled
  trajectory is what the robot tracks and what a correction deforms.

TrajOpt (sequential convex optimisation in a trust region, ``max_iter`` 40) is replaced by this
package's L-BFGS-B optimiser (`phri_data.planning.optimizer`) on the same cost from the same
warm start. Run to convergence, it finds plans "more optimal" than the study's (at the same
weight, cost ~1.5 % lower and the cup feature of the upsampled plan 4.2 instead of the logged
final plans' 5.3–7.3), and the replayed cup and laptop weights drift from the logged ones. A
warm-started replan is therefore kept within `STUDY_TRUST_BOX_RAD` = 0.02 rad of the previous
plan on every joint of the 2 free waypoints, like TrajOpt's trust region. That number is
**fitted to the CoRL 2017 logs, not taken from the study code**: on the 60 condition-B cup,
table and laptop sessions, boxes of 0.01 / 0.015 / 0.02 / 0.03 rad put 17 / 17 / 18 / 17 cup,
20 / 20 / 20 / 20 table and 14 / 15 / 15 / 16 laptop final weights within the issue-11
targets, against 16 / 20 / 13 without a box. The first plan and plans without a warm start
(e.g. the plan under θ* a regret is scored against) are not boxed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Final

import numpy as np
from numpy.typing import NDArray

from phri_data.errors import TaskError
from phri_data.planning.optimizer import TrajectoryOptimizer
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import features as feat
from phri_data.tasks.base import Task

Array = NDArray[np.float64]

STUDY_PLAN_WAYPOINTS: Final = 4
"""Waypoints of the study's TrajOpt plan (trajopt_planner.py line 358)."""
STUDY_STEP_S: Final = 0.5
"""Upsampling step (s) of the tracked plan (pid_trajopt.py lines 151 and 306)."""
STUDY_TRUST_BOX_RAD: Final = 0.02
"""Largest change (rad) of a free waypoint's joint angle in one warm-started replan; fitted
to the CoRL 2017 logs (module docstring), not a study setting."""


@dataclass(frozen=True)
class StudyCostFeatures:
    """The study planner's cost terms Φ_c(ξ) (F,) for a task, so that its cost is θᵀΦ_c.

    Efficiency, cup and table terms are the task's own features; keep-out features (laptop,
    human) are replaced by their speed-weighted form (see the module docstring). Shapes:
    ξ (W, 7) URDF rad; gradients (F, W, 7).
    """

    task: Task
    laptop_center_m: tuple[float, float, float] = feat.LAPTOP_CENTER_WORLD_M
    human_center_m: tuple[float, float, float] = feat.HUMAN_CENTER_WORLD_M

    def features(self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0) -> Array:
        """Φ_c(ξ) (F,)."""
        return self.features_and_gradients(xi, kinematics, smoothing=smoothing)[0]

    def features_and_gradients(
        self, xi: Array, kinematics: ArmKinematics, *, smoothing: float = 0.0
    ) -> tuple[Array, Array]:
        """Φ_c(ξ) (F,) and ∂Φ_c/∂ξ (F, W, 7).

        With a keep-out feature, every term comes from one batch of FK + Jacobians over the
        keep-out sub-steps (waypoints 1..W−1 are their s = 4 sub-steps, as in
        `phri_data.tasks.features.evaluate_with_gradients`): the same numbers, bit for bit, as
        the task's features with the keep-out rows replaced by
        `phri_data.tasks.features.speed_weighted_keepout`, at half the kinematics.
        """
        names = self.task.feature_names
        if not any(name in feat.KEEPOUT_FEATURES for name in names):
            return self.task.features_and_gradients(xi, kinematics, smoothing=smoothing)
        xi = feat.check_waypoints(xi)
        if not (np.isfinite(smoothing) and smoothing >= 0.0):
            raise TaskError(f"smoothing must be a finite number >= 0, got {smoothing}")
        w = len(xi)
        pos, rot, jac = kinematics.ee_poses_and_jacobians(
            feat.substep_configs(xi).reshape(-1, xi.shape[1])
        )
        at_wp = np.arange(w - 1) * feat.KEEPOUT_SUBSTEPS + (feat.KEEPOUT_SUBSTEPS - 1)
        values = np.zeros(len(names))
        grads = np.zeros((len(names), w, xi.shape[1]))
        for k, name in enumerate(names):
            if name == "efficiency":
                values[k], grads[k] = feat.efficiency(xi)
            elif name == "cup":
                values[k], grads[k, 1:] = feat.cup_terms(rot[at_wp], jac[at_wp], smoothing)
            elif name == "table":
                values[k], grads[k, 1:] = feat.table_terms(pos[at_wp], jac[at_wp])
            else:
                center = self.laptop_center_m if name == "laptop" else self.human_center_m
                values[k], grads[k] = feat.speed_weighted_keepout_terms(
                    xi, pos, jac, center, feat.KEEPOUT_RADIUS_M, smoothing
                )
        return values, grads


def upsample(coarse: Array, duration_s: float, step_s: float = STUDY_STEP_S) -> Trajectory:
    """The study's ``upsample``: coarse waypoints (P, 7) spread evenly over [0, duration_s]
    -> waypoints every step_s s, ``ceil(duration_s / step_s) + 1`` of them, linear in between,
    the last one the goal at duration_s (trajopt_planner.py lines 501-527)."""
    n = math.ceil(duration_s / step_s) + 1
    times = np.minimum(np.arange(n, dtype=np.float64) * step_s, duration_s)
    knots = np.linspace(0.0, duration_s, len(coarse))
    fine = np.column_stack([np.interp(times, knots, coarse[:, j]) for j in range(coarse.shape[1])])
    return Trajectory(waypoints_rad=np.asarray(fine, dtype=np.float64), t_s=times)


def coarse_waypoints(plan: Trajectory, n_coarse: int = STUDY_PLAN_WAYPOINTS) -> Array:
    """The coarse plan (n_coarse, 7) behind an upsampled one: the plan at its n_coarse evenly
    spread knot times (exact for `upsample`'s output, whose grid holds every knot)."""
    knots = np.linspace(plan.t_s[0], plan.t_s[-1], n_coarse)
    wp = plan.waypoints_rad
    return np.column_stack([np.interp(knots, plan.t_s, wp[:, j]) for j in range(wp.shape[1])])


@dataclass(frozen=True, eq=False)
class StudyPlanner:
    """Plans like the CoRL 2017 robot (module docstring): ``plan(θ, warm)`` -> the upsampled
    Trajectory (31, 7) over t = 0, 0.5, ..., 15 s, from the task's start to its goal."""

    task: Task
    kinematics: ArmKinematics
    n_coarse: int = STUDY_PLAN_WAYPOINTS
    step_s: float = STUDY_STEP_S
    trust_box_rad: float | None = STUDY_TRUST_BOX_RAD
    _cold: TrajectoryOptimizer = field(init=False, repr=False)
    _warm: TrajectoryOptimizer = field(init=False, repr=False)

    def __post_init__(self) -> None:
        cost = StudyCostFeatures(self.task)
        cold = TrajectoryOptimizer(self.task, self.kinematics, cost_features=cost)
        # boxed: the whitened first stage is unbounded and would always be rerun with bounds
        warm = TrajectoryOptimizer(
            self.task,
            self.kinematics,
            cost_features=cost,
            precondition=self.trust_box_rad is None,
            trust_box_rad=self.trust_box_rad,
        )
        object.__setattr__(self, "_cold", cold)
        object.__setattr__(self, "_warm", warm)

    def plan(self, theta: Array, warm: Trajectory | None = None) -> Trajectory:
        """The plan under θ (F,), warm-started from the previous upsampled plan `warm` (then
        within ``trust_box_rad`` of it, see the module docstring)."""
        if warm is None:
            key = (self.task, self.n_coarse, self.step_s, tuple(np.asarray(theta, dtype=float)))
            memo = _COLD_PLANS.get(key)
            if memo is None:
                memo = _read_only(self._optimise(theta, None, self._cold))
                if len(_COLD_PLANS) >= COLD_PLAN_MEMO_SIZE:
                    _COLD_PLANS.pop(next(iter(_COLD_PLANS)))
                _COLD_PLANS[key] = memo
            return memo
        return self._optimise(theta, coarse_waypoints(warm, self.n_coarse), self._warm)

    def _optimise(
        self, theta: Array, init: Array | None, optimizer: TrajectoryOptimizer
    ) -> Trajectory:
        coarse = optimizer.plan(
            np.asarray(theta, dtype=np.float64),
            self.task.start_q_rad,
            self.task.goal_q_rad,
            self.n_coarse,
            init,
        )
        return upsample(np.asarray(coarse, dtype=np.float64), self.task.duration_s, self.step_s)


COLD_PLAN_MEMO_SIZE: Final = 256
_COLD_PLANS: dict[tuple[object, ...], Trajectory] = {}
"""Plans without a warm start, memoised per process by (task, waypoints, step, θ): such a plan
depends on nothing else, and every simulated session of a task plans the same θ0 and θ* plans
(under half the time of a session). Entries are read-only; the oldest goes first when full."""


def _read_only(plan: Trajectory) -> Trajectory:
    plan.waypoints_rad.setflags(write=False)
    plan.t_s.setflags(write=False)
    return plan
