"""``corl2017`` and ``hri2018``: the study robots' planner and update rules.

Both studies ran the same robot code (``abajcsy/iact_control``; files under ``src/``), branch
``master`` for CoRL 2017 and ``icra2017`` for HRI 2018. Line numbers below are of those files.

``corl2017`` (branch ``master``):

* planner: `phri_data.planning.study_planner.StudyPlanner` (4 waypoints from the fixed start,
  warm start, the study's costs, upsampled every 0.5 s; its docstring cites every line). Its one
  setting not from the study code, a 0.02 rad trust box on warm-started replans, is fitted to
  the logs (see there);
* index rule: ``deform_waypt_idx = self.curr_waypt_idx + 1`` with ``curr_waypt_idx =
  int((t - start_time) / step_time)`` of the upsampled plan (trajopt_planner.py lines 468 and
  549; start_time = 0, step_time = 0.5), and ``curr_waypt_idx = num_waypts - 1`` at or after
  the plan's end (line 545);
* end-of-plan rule: ``if (deform_waypt_idx + self.n) > self.num_waypts: return (None, None)``
  (line 469): no update and no replan (``replan`` returns on ``weights == None``, line 489);
* ΔΦ over the whole upsampled plan (``featurize(waypts_deform)`` − ``featurize(waypts_prev)``,
  lines 425-429), the deformed waypoints moved by ``alpha * H * u_h`` with alpha = −0.01 on
  the sensed torque (lines 85 and 473-476), i.e. μ = +0.01 on the applied torque used here;
* clip [0, max_weight] (lines 449-453) with the gains and maxima of lines 432-446
  (the task's ``update_gain`` and ``theta_max``); the efficiency weight is not learned.

``hri2018`` (branch ``icra2017``): the same planner, deformation and update, except

* T = 20 s (``self.T = 20.0``, pid_trajopt.py line 148), so the upsampled plan has 41
  waypoints (the task's ``duration_s``; ``upsample``, trajopt_planner.py lines 824-850);
* index rule ``int((t + 0.1) / 0.5) + 1``: the robot tracks ``interpolate(t + 0.1)``
  (pid_trajopt.py line 465), which sets ``curr_waypt_idx`` (trajopt_planner.py line 872);
* both task weights are learned in both tasks (cup and table, ``learnWeights`` lines 738-755:
  the study's task numbers 1 and 2 are its ``numFeat``, both run as ``EXP_TASK``), gains 2.0
  and clip [−1, 1] (lines 733-734 and 760-761), i.e. [−θ_max, θ_max] of the task;
* method B (``map-onefeat``) normalises ΔΦ by the study's feature ranges `HRI_FEATURE_RANGES`,
  cup 1.87608702 and table 0.6918574 (``CUP_RANGE``, ``TABLE_RANGE``, lines 35-36; used at
  line 745);
* the TrajOpt seed is a cached plan at the nearest weight of a 0.5 grid (lines 613-630; the
  cache file is not in the logs): here, the previous plan with the trust box, as for CoRL;
  task 2's pose goal (``trajOptPose``, lines 474-582) is the joint goal of ``cup-table``;
* replay of an imported HRI session follows its log (`SessionLog`): the logged plans
  (``replanned/*.json``: the original plan and every replan) are the plans in force
  (`replay_logged_plans`), and the window starts after the index the robot last set
  (`logged_index`).

The replan-versus-index race. The study robot set ``curr_waypt_idx`` from the time of each
joint reading (~10 Hz on the Jaco) and reset it to 0 at the start of each replan (master line
493, icra2017 line 801); a torque sample handled before the next reading therefore deformed
from waypoint 1. Without a log (simulation; every CoRL replay) these profiles always use the
index of the sample's own time. With an HRI log, `logged_index` uses the last logged joint
reading and the index 0 when that reading came before the last replan's reset. When in an
update the reset fell is not logged: the robot first computed ΔΦ (``learnWeights``) and then
replanned, and `REPLAN_RESET_FRACTION` = 0.55 of the time from torque sample to logged replan
is fitted to the logs. From the study's own state, the rule then reproduces 89.6 % of the 2 279
updates of the imported HRI 2018 sessions to 1e-4 (91.3 % of 2 281 straight from the raw files,
whose times are not rounded to the millisecond), and the index 1 almost all of the rest
(`docs/learners.md`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Final

import numpy as np

from phri_data.learners.base import Array, LearnerContext, Observation
from phri_data.learners.profiles.base import LoggedPlan, SessionLog, task_context
from phri_data.planning.deformation import deformation_vector
from phri_data.planning.study_planner import STUDY_STEP_S, StudyPlanner, upsample
from phri_data.planning.trajectory import Trajectory
from phri_data.robot.kinematics import ArmKinematics
from phri_data.tasks import Task

STUDY_MU_RAD_PER_NM: Final = 0.01
"""|alpha| of the study code (trajopt_planner.py line 85 of master, 136 of icra2017), on the
applied torque."""
HRI_LEAD_S: Final = 0.1
"""The HRI 2018 robot tracked its plan 0.1 s ahead (``interpolate(t + 0.1)``, pid_trajopt.py
line 465 of icra2017)."""
REPLAN_RESET_FRACTION: Final = 0.55
"""Where in an update's compute time (from its torque sample to its logged replan) the HRI 2018
robot reset ``curr_waypt_idx``: **fitted to the HRI 2018 logs, not a study setting** (module
docstring). Of the 2 281 updates in the raw logs, fractions 0 / 0.3 / 0.5 / 0.55 / 0.6 / 0.7
reproduce 87.4 / 88.9 / 90.6 / 91.3 / 91.3 / 88.9 % to 1e-4 from the study's own state."""
HRI_FEATURE_RANGES: Final = {"cup": 1.87608702, "table": 0.6918574}
"""Feature ranges of the HRI 2018 one-feature update (trajopt_planner.py lines 35-36 of
icra2017), in the study's feature units (per upsampled plan)."""


@dataclass(frozen=True)
class StudyIndexRule:
    """The study's deformation window: ξ_R = the whole upsampled plan (W, 7); ξ_H moves
    waypoints d .. d + n − 1 by μ H u_H, the goal waypoint included when the window reaches it,
    as in the study; None when d + n > W (no update).

    d = ``curr_waypt_idx`` + 1, the index the robot last set: without a session log, that of
    the sample's own time, int((t + lead_s) / 0.5) (W − 1 at or after the plan's end). With a
    log (`logged_index`), that of the robot's last joint reading, or 0 when it has not read
    its joints since its last replan began.
    """

    lead_s: float = 0.0
    log: SessionLog | None = None

    def __call__(
        self, plan: Trajectory, obs: Observation, mu: float, n_deform: int
    ) -> tuple[Array, Trajectory] | None:
        w = plan.n_waypoints
        duration = float(plan.t_s[-1] - plan.t_s[0])
        if self.log is None:
            idx = self.time_index(float(obs.t_s) - float(plan.t_s[0]), duration, w)
        else:
            idx = logged_index(self.log, float(obs.t_s), self.lead_s, duration, w)
        start = idx + 1
        if start + n_deform > w:
            return None
        xi_r = np.asarray(plan.waypoints_rad, dtype=np.float64)
        xi_h = xi_r.copy()
        h = deformation_vector(n_deform)
        xi_h[start : start + n_deform] += mu * h[:, None] * np.asarray(obs.tau_human_Nm)[None, :]
        return xi_r, Trajectory(waypoints_rad=xi_h, t_s=plan.t_s)

    def time_index(self, t_s: float, duration_s: float, n_waypoints: int) -> int:
        """``interpolate(t + lead_s)``'s ``curr_waypt_idx`` (module docstring)."""
        t = t_s + self.lead_s
        return n_waypoints - 1 if t >= duration_s else max(int(t / STUDY_STEP_S), 0)


def logged_index(
    log: SessionLog, t_s: float, lead_s: float, duration_s: float, n_waypoints: int
) -> int:
    """``curr_waypt_idx`` at an interaction sample at t_s, from the robot's log: the index of
    its last joint reading before t_s (``interpolate(t_a + lead_s)``), or 0 when that reading
    came before the reset of its last replan. That replan is the last logged plan before t_s
    (logged at t_p), made for the interaction sample before it (at t_u); its reset is taken at
    t_u + `REPLAN_RESET_FRACTION` × (t_p − t_u) (module docstring)."""
    rule = StudyIndexRule(lead_s)
    plan_t = log.plan_t_s
    # A sample handled right after a replan may share its logged millisecond: "right".
    k = int(np.searchsorted(plan_t, t_s, side="right")) - 1
    since = -np.inf
    if k >= 0 and plan_t[k] > 0.0:
        j = int(np.searchsorted(log.interaction_t_s, plan_t[k], side="left")) - 1
        if j >= 0:
            update_t = float(log.interaction_t_s[j])
            since = update_t + REPLAN_RESET_FRACTION * (float(plan_t[k]) - update_t)
    a = int(np.searchsorted(log.angle_t_s, t_s, side="left")) - 1
    if a < 0:
        return rule.time_index(t_s, duration_s, n_waypoints)
    if log.angle_t_s[a] <= since:
        return 0
    return rule.time_index(float(log.angle_t_s[a]), duration_s, n_waypoints)


study_index_deformation = StudyIndexRule()
"""The CoRL 2017 window (lead 0 s)."""

PlanFn = Callable[..., Trajectory]


def replay_logged_plans(planned: PlanFn, logged: Sequence[LoggedPlan], theta0: Array) -> PlanFn:
    """A plan function whose plans in force are the logged ones, each upsampled every 0.5 s:

    * the initial plan (θ = θ0 from the start at t = 0, no warm start) is the plan logged at
      t = 0, when there is one;
    * a replan after an update at t (a warm start given) is the first plan logged after t;
    * anything else (another θ from the start, e.g. the θ* plan a score compares with; a
      replan after the last logged plan) is `planned`'s.
    """
    times = np.array([p.t_s for p in logged], dtype=np.float64)
    fine = [upsample(p.plan.waypoints_rad, float(p.plan.t_s[-1] - p.plan.t_s[0])) for p in logged]
    theta0 = np.asarray(theta0, dtype=np.float64)

    def plan(
        theta: Array, q_start: Array | None, t_start_s: float, warm: Trajectory | None = None
    ) -> Trajectory:
        if warm is None:
            initial = q_start is None and t_start_s == 0.0 and np.array_equal(theta, theta0)
            if initial and times.size and times[0] == 0.0:
                return fine[0]
            return planned(theta, q_start, t_start_s)
        k = int(np.searchsorted(times, t_start_s, side="right"))
        if k < len(fine):
            return fine[k]
        return planned(theta, q_start, t_start_s, warm)

    return plan


def _study_plan(task: Task, kinematics: ArmKinematics) -> PlanFn:
    planner = StudyPlanner(task, kinematics)

    def plan(
        theta: Array, q_start: Array | None, t_start_s: float, warm: Trajectory | None = None
    ) -> Trajectory:
        # The study always replanned from its fixed start at t = 0 (pid_trajopt.py l. 306).
        return planner.plan(np.asarray(theta, dtype=np.float64), warm)

    return plan


class Corl2017Profile:
    """The CoRL 2017 robot's planner and update rules (module docstring). A session log is
    ignored (the CoRL logs hold only the first and the last plan)."""

    name = "corl2017"
    follows_logs = False
    summary = (
        "CoRL 2017 study robot: 4-waypoint plan from the fixed start, upsampled every 0.5 s; "
        "window int(t/0.5)+1; no update past the plan's end; clip [0, max]"
    )

    def build(
        self, task: Task, kinematics: ArmKinematics, log: SessionLog | None = None
    ) -> LearnerContext:
        return task_context(
            task,
            kinematics,
            plan=_study_plan(task, kinematics),
            profile=self.name,
            theta_min=np.asarray(task.theta_min, dtype=np.float64),
            mu_rad_per_nm=STUDY_MU_RAD_PER_NM,
            deform=study_index_deformation,
        )


class Hri2018Profile:
    """The HRI 2018 robot's planner and update rules (module docstring); replays a session log."""

    name = "hri2018"
    follows_logs = True
    summary = (
        "HRI 2018 study robot: as corl2017 with window int((t+0.1)/0.5)+1, clip [-max, max], "
        "the study's feature ranges; replays the logged plans"
    )

    def build(
        self, task: Task, kinematics: ArmKinematics, log: SessionLog | None = None
    ) -> LearnerContext:
        plan = _study_plan(task, kinematics)
        if log is not None and log.plans:
            plan = replay_logged_plans(plan, log.plans, np.asarray(task.theta0))
        learned = np.asarray(task.update_gain, dtype=np.float64) != 0
        theta_max = np.asarray(task.theta_max, dtype=np.float64)
        theta_min = np.where(learned, -theta_max, np.asarray(task.theta_min, dtype=np.float64))
        ranges = {f: HRI_FEATURE_RANGES[f] for f in task.feature_names if f in HRI_FEATURE_RANGES}
        return task_context(
            task,
            kinematics,
            plan=plan,
            profile=self.name,
            theta_min=theta_min,
            mu_rad_per_nm=STUDY_MU_RAD_PER_NM,
            deform=StudyIndexRule(HRI_LEAD_S, log),
            feature_ranges=ranges,
        )


CORL2017_PROFILE: Final = Corl2017Profile()
"""The registered ``corl2017`` profile (`phri_data.learners.profiles.PROFILES`)."""
HRI2018_PROFILE: Final = Hri2018Profile()
"""The registered ``hri2018`` profile (`phri_data.learners.profiles.PROFILES`)."""
