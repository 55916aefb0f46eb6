"""Learner profiles: how a learner's context plans and turns a correction into an update.

A profile builds the `LearnerContext` of a task (`LearnerProfile.build`); it owns the
planner, the deformation rule (which waypoints a correction moves, and when it makes no
update), the weight clip range and the default deformation step μ. One registry,
`PROFILES`; `phri_data.learners.context.build_learner_context` picks one by name.

* ``dense``: 31 free waypoints, replanned from the measured (t, q); the deformation window is
  the 5 waypoints after t, truncated at the goal; clip [0, θ_max]; μ = 0.002 rad/(N·m).
* ``corl2017``: the study's 4-waypoint plan from the fixed start, upsampled every 0.5 s; the
  window is waypoints int(t/0.5)+1 .. +5 of the upsampled plan, no update past its end;
  clip [0, θ_max]; μ = 0.01 rad/(N·m).

``dense`` is this package's own planner (`phri_data.planning.optimizer`, every waypoint of the
task grid free) and the default in simulation. ``corl2017`` reproduces the CoRL 2017 robot
(``abajcsy/iact_control``, branch ``master``, files under ``src/``):

* planner: `phri_data.planning.study_planner.StudyPlanner` (4 waypoints, warm start, the
  study's costs, upsampling; its docstring cites every line). Its one setting not from the
  study code, a 0.02 rad trust box on warm-started replans, is fitted to the logs (see there);
* index rule: ``deform_waypt_idx = self.curr_waypt_idx + 1`` with ``curr_waypt_idx =
  int((t - start_time) / step_time)`` of the upsampled plan (trajopt_planner.py lines 468 and
  549; start_time = 0, step_time = 0.5), and ``curr_waypt_idx = num_waypts - 1`` at or
  after the plan's end (line 545);
* end-of-plan rule: ``if (deform_waypt_idx + self.n) > self.num_waypts: return (None, None)``
  (line 469): no update and no replan (``replan`` returns on ``weights == None``, line 489);
* ΔΦ over the whole upsampled plan (``featurize(waypts_deform)`` − ``featurize(waypts_prev)``,
  lines 425-429), the deformed waypoints moved by ``alpha * H * u_h`` with alpha = −0.01 on
  the sensed torque (lines 85 and 473-476), i.e. μ = +0.01 on the applied torque used here;
* clip [0, max_weight] (lines 449-453) with the gains and maxima of lines 432-446
  (the task's ``update_gain`` and ``theta_max``); the efficiency weight is not learned.

Not reproduced (the logs cannot resolve it): after each replan the study reset
``curr_waypt_idx`` to 0 (line 493) until the next joint-angle callback, so a torque sample
handled before that callback deformed from waypoint 1; this profile always uses the index of
the sample's own time.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Final, Protocol

import numpy as np

from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.planning.deformation import deform, deformation_vector
from phri_data.planning.interpolation import WaypointInterpolator
from phri_data.planning.optimizer import TrajectoryOptimizer
from phri_data.planning.study_planner import STUDY_STEP_S, StudyPlanner
from phri_data.planning.trajectory import Trajectory
from phri_data.registry import Registry
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import Task

HOLD_S = 0.5
"""A dense replan after the last waypoint time holds the goal from t to t + HOLD_S."""
DENSE_MU_RAD_PER_NM: Final = 0.002
"""μ of the dense profile (see `phri_data.learners.map_update`)."""
STUDY_MU_RAD_PER_NM: Final = 0.01
"""|alpha| of the study code (trajopt_planner.py line 85), on the applied torque."""


class LearnerProfile(Protocol):
    """A named way of planning and updating (see the module docstring)."""

    name: str
    summary: str

    def build(self, task: Task, kinematics: ArmKinematics) -> LearnerContext:
        """The learner context of `task` under this profile."""
        ...


def _features(task: Task, kinematics: ArmKinematics) -> Callable[[Array], Array]:
    def features(xi: Array) -> Array:
        return np.asarray(task.features(xi, kinematics), dtype=np.float64)

    return features


def _context(task: Task, kinematics: ArmKinematics, **rules: object) -> LearnerContext:
    return LearnerContext(
        task_name=task.name,
        task_kind=task.kind,
        feature_names=tuple(task.feature_names),
        theta0=np.asarray(task.theta0, dtype=np.float64),
        theta_star=np.asarray(task.theta_star, dtype=np.float64),
        theta_max=np.asarray(task.theta_max, dtype=np.float64),
        update_gain=np.asarray(task.update_gain, dtype=np.float64),
        duration_s=float(task.duration_s),
        features=_features(task, kinematics),
        **rules,  # type: ignore[arg-type]
    )


def deform_rest_of_plan(
    plan: Trajectory, obs: Observation, mu: float, n_deform: int
) -> tuple[Array, Trajectory] | None:
    """Dense rule: ξ_R (W', 7) = the current state (obs.t_s, obs.q_rad) followed by the plan's
    waypoints after obs.t_s; ξ_H moves the n_deform waypoints after the current state by
    μ H u_H (`deform`, truncated at the goal). None when no free waypoint is left."""
    start = plan.next_index(obs.t_s)
    if start >= plan.n_waypoints - 1:
        return None
    times = np.concatenate([[obs.t_s], plan.t_s[start:]])
    xi_r = np.vstack([obs.q_rad, plan.waypoints_rad[start:]])
    xi_h = deform(xi_r, obs.tau_human_Nm, start_index=1, mu=mu, n=n_deform)
    return xi_r, Trajectory(waypoints_rad=xi_h, t_s=times)


def study_index_deformation(
    plan: Trajectory, obs: Observation, mu: float, n_deform: int
) -> tuple[Array, Trajectory] | None:
    """CoRL 2017 rule (module docstring): ξ_R = the whole upsampled plan (W, 7); ξ_H moves
    waypoints d .. d + n − 1 by μ H u_H, d = int(t / 0.5) + 1 (W at or after the plan's end),
    the goal waypoint included when the window reaches it, as in the study; None when
    d + n > W."""
    w = plan.n_waypoints
    t = float(obs.t_s) - float(plan.t_s[0])
    idx = w - 1 if t >= plan.t_s[-1] - plan.t_s[0] else max(int(t / STUDY_STEP_S), 0)
    start = idx + 1
    if start + n_deform > w:
        return None
    xi_r = np.asarray(plan.waypoints_rad, dtype=np.float64)
    xi_h = xi_r.copy()  # the study's window may include the goal waypoint (line 476)
    h = deformation_vector(n_deform)
    xi_h[start : start + n_deform] += mu * h[:, None] * np.asarray(obs.tau_human_Nm)[None, :]
    return xi_r, Trajectory(waypoints_rad=xi_h, t_s=plan.t_s)


class DenseProfile:
    """This package's planner: every waypoint of the task grid free, replanned from (t, q)."""

    name = "dense"
    summary = "31 free waypoints, replanned from the measured (t, q); window after t"

    def build(self, task: Task, kinematics: ArmKinematics) -> LearnerContext:
        optimizer = TrajectoryOptimizer(task, kinematics)
        grid = np.asarray(task.waypoint_times_s(), dtype=np.float64)
        start = np.asarray(task.start_q_rad, dtype=np.float64)
        goal = np.asarray(task.goal_q_rad, dtype=np.float64)
        lower, upper = kinematics.lower_rad, kinematics.upper_rad

        def plan(
            theta: Array, q_start: Array | None, t_start_s: float, warm: Trajectory | None = None
        ) -> Trajectory:
            if q_start is None:
                times, q0 = grid, start
            else:
                later = grid[grid > t_start_s + 1e-6]
                if later.size == 0:
                    return Trajectory(
                        np.vstack([q_start, goal]), np.array([t_start_s, t_start_s + HOLD_S])
                    )
                times = np.concatenate([[t_start_s], later])
                # A hard push can drive a joint past its limit (MuJoCo's soft limits); the new
                # plan starts at the nearest configuration inside the limits.
                q0 = np.clip(np.asarray(q_start, dtype=np.float64), lower, upper)
            if len(times) == 2:
                return Trajectory(np.vstack([q0, goal]), times)
            init = None
            if warm is not None:
                init = WaypointInterpolator(warm.waypoints_rad, warm.t_s)(times)[0]
            theta = np.asarray(theta, dtype=np.float64)
            waypoints = optimizer.plan(theta, q0, goal, len(times), init)
            return Trajectory(np.asarray(waypoints, dtype=np.float64), times)

        return _context(
            task,
            kinematics,
            plan=plan,
            profile=self.name,
            theta_min=np.asarray(task.theta_min, dtype=np.float64),
            mu_rad_per_nm=DENSE_MU_RAD_PER_NM,
            deform=deform_rest_of_plan,
        )


class Corl2017Profile:
    """The CoRL 2017 robot's planner and update rules (module docstring)."""

    name = "corl2017"
    summary = (
        "CoRL 2017 study robot: 4-waypoint plan from the fixed start, upsampled every 0.5 s; "
        "window int(t/0.5)+1; no update past the plan's end"
    )

    def build(self, task: Task, kinematics: ArmKinematics) -> LearnerContext:
        planner = StudyPlanner(task, kinematics)

        def plan(
            theta: Array, q_start: Array | None, t_start_s: float, warm: Trajectory | None = None
        ) -> Trajectory:
            # The study always replanned from its fixed start at t = 0 (pid_trajopt.py l. 306).
            return planner.plan(np.asarray(theta, dtype=np.float64), warm)

        return _context(
            task,
            kinematics,
            plan=plan,
            profile=self.name,
            theta_min=np.asarray(task.theta_min, dtype=np.float64),
            mu_rad_per_nm=STUDY_MU_RAD_PER_NM,
            deform=study_index_deformation,
        )


PROFILES: Registry[LearnerProfile] = Registry("learner profile")
PROFILES.register("dense", DenseProfile())
PROFILES.register("corl2017", Corl2017Profile())

DEFAULT_PROFILE: Final = "dense"
"""The profile of simulated sessions and of sessions from an unknown source."""
PROFILE_OF_SOURCE: Final = {"iact-corl2017": "corl2017"}
"""Default profile of an imported session, by its sessions.parquet ``source`` (importer)."""


def default_profile(source: str | None) -> str:
    """The profile a session from `source` (None / "simulation": simulated) replays under."""
    return PROFILE_OF_SOURCE.get(source or "", DEFAULT_PROFILE)
