"""What a session did, recorded as it runs, and its summary metrics (docs/metrics.md columns)."""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from phri_data import metrics
from phri_data.learners.base import Learner, Observation
from phri_data.planning.trajectory import Trajectory
from phri_data.recorders.config import simulated_participant
from phri_data.robot.world import PHYSICS_DT_S
from phri_data.schema.records import (
    CorrectionRecord,
    EventRecord,
    PlanRecord,
    StepBlock,
    ThetaRecord,
)

if TYPE_CHECKING:
    from phri_data.recorders.setup import SessionSetup
    from phri_data.recorders.sink import SessionSink

Array = NDArray[np.float64]
GOAL_TOLERANCE_M = 0.05


@dataclass
class SessionTrace:
    """Interaction samples, θ̂ history, corrections, plans and events of one session."""

    setup: SessionSetup
    sample_period_s: float
    sample_t_ns: list[int] = field(default_factory=list)
    sample_tau: list[Array] = field(default_factory=list)
    sample_interacting: list[bool] = field(default_factory=list)
    theta_t_ns: list[int] = field(default_factory=list)
    theta: list[Array] = field(default_factory=list)
    plans: list[PlanRecord] = field(default_factory=list)
    corrections: list[CorrectionRecord] = field(default_factory=list)
    events: list[EventRecord] = field(default_factory=list)
    _open: dict[str, Any] | None = None
    _closed_ns: list[int] = field(default_factory=list)

    @classmethod
    def empty(cls, setup: SessionSetup) -> SessionTrace:
        return cls(setup=setup, sample_period_s=setup.config.block_s)

    def _event(self, writer: SessionSink, rec: EventRecord) -> None:
        self.events.append(rec)
        writer.write_event(rec)

    def record_plan(self, learner: Learner, t_ns: int, writer: SessionSink) -> None:
        """Log a new plan (and the deformation that led to it) and the current θ̂."""
        kin = self.setup.kinematics
        theta = np.zeros(0) if learner.theta_ is None else learner.theta_.copy()
        if learner.deformed_ is not None and t_ns > 0:
            self._plan(writer, "deformed", learner.deformed_, t_ns, theta, kin)
        self._plan(writer, "planned", learner.plan(), t_ns, theta, kin)
        if t_ns > 0:
            self._event(writer, EventRecord(t_ns, "replan", {"plan": len(self.plans) - 1}))
        if not self.theta or not np.array_equal(self.theta[-1], theta):
            self.theta_t_ns.append(t_ns)
            self.theta.append(theta)
            writer.write_theta(ThetaRecord(t_ns, theta))

    def _plan(
        self,
        writer: SessionSink,
        kind: str,
        traj: Trajectory,
        t_ns: int,
        theta: Array,
        kin: Any,
    ) -> None:
        rec = PlanRecord(
            t_ns=t_ns,
            kind=kind,
            waypoints_rad=traj.waypoints_rad,
            waypoint_t_ns=np.round(traj.t_s * 1e9).astype(np.int64),
            ee_path_world_m=kin.ee_positions(traj.waypoints_rad),
            theta=theta,
        )
        self.plans.append(rec)
        writer.write_plan(rec)

    def record_sample(
        self, writer: SessionSink, obs: Observation, t_ns: int, theta_before: Array | None
    ) -> None:
        """Log one interaction sample; open / close corrections on its flag."""
        self.sample_t_ns.append(t_ns)
        self.sample_tau.append(obs.tau_human_Nm)
        self.sample_interacting.append(obs.interacting)
        before = np.zeros(0) if theta_before is None else theta_before
        if obs.interacting and self._open is None:
            self._open = {
                "start": t_ns - round(self.sample_period_s * 1e9),
                "first": len(self.sample_tau) - 1,
                "theta_before": before,
            }
            self._event(
                writer,
                EventRecord(
                    self._open["start"], "correction_start", {"index": len(self.corrections)}
                ),
            )
        elif not obs.interacting and self._open is not None:
            self._close(writer, t_ns - round(self.sample_period_s * 1e9), t_ns)

    def _close(self, writer: SessionSink, t_end_ns: int, t_closed_ns: int) -> None:
        """Log the open correction, ended at its last interacting sample `t_end_ns` and closed by
        the sample at `t_closed_ns` (the first quiet one, or the session's end). Its theta_after
        is set by `finish`: the θ̂ logged by then, once the learner processed that sample too."""
        if self._open is None:
            return
        self._closed_ns.append(t_closed_ns)
        theta_after = self.theta[-1] if self.theta else np.zeros(0)
        first = self._open["first"]
        last = len(self.sample_tau) if self.sample_interacting[-1] else len(self.sample_tau) - 1
        tau = np.array(self.sample_tau[first:last]).reshape(-1, 7)
        self.corrections.append(
            CorrectionRecord(
                index=len(self.corrections),
                t_start_ns=self._open["start"],
                t_end_ns=t_end_ns,
                n_samples=len(tau),
                effort_l2_Nm=metrics.effort_l2_Nm(tau),
                effort_abs_Nm=metrics.effort_abs_Nm(tau),
                effort_force_Ns=0.0,
                peak_force_N=0.0,
                theta_before=self._open["theta_before"],
                theta_after=theta_after,
            )
        )
        self._event(
            writer, EventRecord(t_end_ns, "correction_end", {"index": len(self.corrections) - 1})
        )
        self._open = None

    def finish(self, writer: SessionSink, q_final: Array, t_end_ns: int) -> None:
        """Close an open correction, set every correction's theta_after and log the
        end-of-session events.

        theta_after is the last θ̂ logged at or before the sample that closed the correction:
        a learner that updates on the first quiet sample (``rrc``) has logged its update at
        that sample's time, one that updates during the correction (``map``) nothing since its
        end. Read from the θ̂ history alone, so the tables regenerated from an MCAP agree."""
        if self._open is not None:
            self._close(writer, t_end_ns, t_end_ns)
        times = np.asarray(self.theta_t_ns, dtype=np.int64)
        for i, closed in enumerate(self._closed_ns):
            j = int(np.searchsorted(times, closed, side="right")) - 1
            if j >= 0:
                after = np.array(self.theta[j], dtype=np.float64)
                self.corrections[i] = dataclasses.replace(self.corrections[i], theta_after=after)
        goal_ee = self.setup.kinematics.ee_position(np.asarray(self.setup.task.goal_q_rad))
        err = float(np.linalg.norm(self.setup.kinematics.ee_position(q_final) - goal_ee))
        if err <= GOAL_TOLERANCE_M:
            self._event(writer, EventRecord(t_end_ns, "goal_reached", {"ee_error_m": err}))
        self._event(writer, EventRecord(t_end_ns, "session_end", {"ee_error_m": err}))


def fill_correction_forces(trace: SessionTrace, steps: list[StepBlock]) -> None:
    """Set effort_force_Ns and peak_force_N of every correction from the 1 kHz wrench."""
    t = np.concatenate([b.t_ns for b in steps])
    force = np.linalg.norm(np.concatenate([b.wrench_ee_N[:, :3] for b in steps]), axis=1)
    for i, c in enumerate(trace.corrections):
        mask = (t >= c.t_start_ns) & (t < c.t_end_ns)
        seg = force[mask]
        trace.corrections[i] = CorrectionRecord(
            **{
                **c.__dict__,
                "effort_force_Ns": float(seg.sum() * PHYSICS_DT_S),
                "peak_force_N": float(seg.max()) if seg.size else 0.0,
            }
        )


def executed_waypoints(steps: list[StepBlock], q_final: Array, grid_t_s: Array) -> Array:
    """Joint angles (W, 7) of the executed motion at the task's waypoint times."""
    t = np.concatenate([b.t_ns for b in steps])
    q = np.vstack([*[b.q_rad for b in steps], q_final[None]])
    t = np.append(t, t[-1] + round(PHYSICS_DT_S * 1e9))
    idx = np.searchsorted(t, np.round(grid_t_s * 1e9).astype(np.int64))
    return q[np.clip(idx, 0, len(q) - 1)]


def goal_position(setup: SessionSetup) -> Array:
    """The task's goal EE position (3,) m, world: a collaborative task's Cartesian goal, else
    the EE position of the goal configuration."""
    goal = getattr(setup.task, "goal_pos_world_m", None)
    if goal is not None:
        return np.asarray(goal, dtype=np.float64)
    return setup.kinematics.ee_position(np.asarray(setup.task.goal_q_rad, dtype=np.float64))


def session_summary(
    setup: SessionSetup, trace: SessionTrace, steps: list[StepBlock], q_final: Array
) -> dict[str, Any]:
    """One sessions.parquet row: ids, human parameters, θ's and the metric columns
    (`phri_data.metrics`)."""
    task, ctx = setup.task, setup.context
    theta_star = np.asarray(task.theta_star, dtype=np.float64)
    grid = np.asarray(task.waypoint_times_s(), dtype=np.float64)
    grid = grid[grid <= setup.duration_s + 1e-9]
    xi_exec = executed_waypoints(steps, q_final, grid)
    phi_exec = ctx.features(xi_exec)
    phi_opt = ctx.features(setup.optimal.waypoints_rad)
    theta_hist = np.array(trace.theta)
    theta_final = theta_hist[-1]
    tau = np.array(trace.sample_tau).reshape(-1, 7)
    flags = np.array(trace.sample_interacting, dtype=bool)
    force = np.concatenate([b.wrench_ee_N[:, :3] for b in steps])
    cfg = setup.config
    row: dict[str, Any] = {
        "session_id": cfg.session_id,
        "index": cfg.index,
        "seed": cfg.seed,
        "task": cfg.task,
        "learner": cfg.learner,
        "human": cfg.human,
        "participant": simulated_participant(cfg),
        "study": None,
        "condition": cfg.learner,
        "attempt": None,
        "campaign_id": cfg.campaign_id or None,
        "episode": cfg.episode if cfg.campaign_id else None,
        "human_params_json": json.dumps(setup.human.params_dict(), sort_keys=True),
        "config_json": json.dumps(cfg.to_dict(), sort_keys=True),
        "feature_names": list(task.feature_names),
        "theta0": [float(v) for v in task.theta0],
        "theta_star": [float(v) for v in theta_star],
        "theta_final": [float(v) for v in theta_final],
        "duration_s": float(setup.duration_s),
        "n_steps": int(sum(len(b) for b in steps)),
        "source": "simulation",
        "effort_l2_Nm": metrics.effort_l2_Nm(tau[flags]),
        "effort_abs_Nm": metrics.effort_abs_Nm(tau[flags]),
        "effort_force_Ns": metrics.effort_force_Ns(force, PHYSICS_DT_S),
        "interaction_time_s": metrics.interaction_time_s(int(flags.sum()), trace.sample_period_s),
        "n_corrections": metrics.count_corrections(flags),
        "task_cost": float(phi_exec[1:].sum()),
        "efficiency_cost": float(phi_exec[0]),
        "regret": metrics.regret(theta_star, phi_exec, phi_opt),
        "final_regret": metrics.regret(theta_star, ctx.start_plan_features(theta_final), phi_opt),
        "theta_angle_rad": metrics.theta_angle_rad(theta_final, theta_star),
        "theta_l2": metrics.theta_l2(theta_final, theta_star),
        "weight_path": metrics.weight_path(theta_hist),
        "undo_count": metrics.undo_count(theta_hist, theta_star),
        "episode_return": metrics.episode_return(theta_star, phi_exec),
        "final_distance": metrics.final_distance(
            steps[0].ee_pos_world_m[0], steps[-1].ee_pos_world_m[-1], goal_position(setup)
        ),
    }
    return row
