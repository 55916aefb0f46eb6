"""A `StudySession` (as logged) -> the records, tables and summary of a phri-data session.

Time axis. The study logs are ~10 Hz, not 1 kHz, and their sample times differ per file.
Every time column already counts seconds from the study's own origin (the robot reaching the
start of the path; its first tracked sample is at t < 1 ms), so t = 0 of the session *is* that
origin and ``t_ns = round(t_s · 1000) ms`` — whole milliseconds (the logs' timestamps jitter by
milliseconds anyway, and whole milliseconds let every row carry its /tf). Samples of all files
are never shifted, resampled or merged beyond that rounding.

Steps table (``tables/steps/<id>.parquet``, and the 1 kHz topics of the MCAP): one row per
*logged* sample, the sorted union of the ``tracked`` times and the ``force`` times (a force
sample that falls on the millisecond of a tracked sample shares its row):

* rows at tracked times carry the logged joint angles exactly (converted to the twin's URDF
  convention, `study_to_urdf`: +π on joint 3); rows at force-only times carry the angles
  linearly interpolated between the neighbouring tracked samples (held at the ends);
* ``qd_rad_s``: central differences of the tracked angles (`numpy.gradient`), interpolated
  likewise; ``ee_pos_world_m`` / ``ee_quat_world_xyzw``: forward kinematics of the twin;
* ``tau_human_Nm``: the logged torques at force rows, 0 elsewhere — the study logged only
  interaction samples (torques below its threshold zeroed), so a row is an interaction sample
  exactly when its human torque is nonzero (`phri_data.learners.observations.logged_samples`).
  **Sign**: the Jaco logs the torque its joints sense, the opposite of the torque the person
  applies — the study code deforms the plan along ``alpha * H * u_h`` with ``alpha = -0.01``
  (``trajopt_planner.py``, both studies). This package's τ_H is the applied torque (Jᵀ F_H,
  deformed along +μ H τ_H), so the importer stores ``τ_H = STUDY_TORQUE_SIGN · logged`` =
  −logged, like the +π on joint 3 a convention conversion (norms, hence effort, unchanged);
* ``tau_cmd_Nm`` and ``wrench_ee_N`` were not logged: zeros.

Other records: /plan and /plan/deformed from the logged plans (their waypoints spread evenly
over the plan duration), /learner/theta from the logged weights, /events with corrections
(runs of interaction samples less than `CORRECTION_GAP_S` apart), replans (every logged weight
update: both studies replanned after each), goal_reached (EE within 5 cm of the task goal at
the last tracked sample) and session_end.

Summary row (``tables/sessions.parquet``): `phri_data.importers.session_row`.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray
from scipy.spatial.transform import Rotation

import phri_data
from phri_data import metrics
from phri_data.faults import NO_FAULTS, Faults, Stage
from phri_data.importers.base import PARTICIPANT, StudyImporter, StudySession
from phri_data.importers.csvlog import StudyLogError
from phri_data.importers.session_row import SAMPLE_PERIOD_S, session_facts, summary_row
from phri_data.importers.task_model import TaskModel
from phri_data.recorders.mcap_writer import SessionMcapWriter
from phri_data.recorders.summary import GOAL_TOLERANCE_M
from phri_data.robot.description import JOINT_NAMES, study_to_urdf, urdf_text
from phri_data.robot.kinematics import ArmKinematics
from phri_data.schema.records import (
    FORMAT_VERSION,
    CorrectionRecord,
    EventRecord,
    PlanRecord,
    StepBlock,
    ThetaRecord,
)
from phri_data.store.atomic import fsync_dir, temporary_path
from phri_data.store.dataset_tables import correction_rows, plan_rows
from phri_data.store.manifest import sha256_file
from phri_data.store.tables import write_steps_table
from phri_data.tasks import Task

Array = NDArray[np.float64]
MS_NS: Final = 1_000_000
STUDY_TORQUE_SIGN: Final = -1.0
"""τ_H (applied by the person, this package's convention) = STUDY_TORQUE_SIGN × logged torque."""
CORRECTION_GAP_S: Final = 0.15
"""Interaction samples further apart than this (1.5 sample periods) start a new correction."""


def to_ns(t_s: Array) -> NDArray[np.int64]:
    """Seconds -> whole milliseconds in ns (the import's time axis, module docstring)."""
    return np.round(np.asarray(t_s, dtype=np.float64) * 1000.0).astype(np.int64) * MS_NS


@dataclass(frozen=True)
class BuiltSession:
    """Everything written for one imported session (records in time order per topic)."""

    session_id: str
    steps: StepBlock
    plans: list[PlanRecord]
    thetas: list[ThetaRecord]
    events: list[EventRecord]
    corrections: list[CorrectionRecord]
    summary: dict[str, Any]
    metadata: dict[str, str]
    config_json: bytes


def check_session(s: StudySession) -> None:
    """Raise `StudyLogError` (naming the session's files) for content the builder cannot use."""
    if len(s.tracked_t_s) < 2:
        raise StudyLogError(
            f"{s.source_files[0]}: session {s.session_id}: needs >= 2 tracked samples, "
            f"got {len(s.tracked_t_s)}"
        )
    if s.role == PARTICIPANT and len(s.theta) == 0:
        raise StudyLogError(f"{s.source_files[0]}: session {s.session_id}: no weights logged")


def build_session(
    s: StudySession, importer: StudyImporter, model: TaskModel, index: int, folder: Path
) -> BuiltSession:
    """Turn one logged session into its records, rows and metadata (see the module doc)."""
    check_session(s)
    kin, task = model.kinematics, model.task
    steps = _steps(s, kin)
    theta_t_ns = to_ns(s.theta_t_s)
    plans = [_plan(p, kin, s, theta_t_ns) for p in s.plans]
    thetas = [ThetaRecord(int(t), th.copy()) for t, th in zip(theta_t_ns, s.theta, strict=True)]
    corrections = _corrections(s, theta_t_ns)
    events = _events(s, corrections, theta_t_ns, kin, task)
    facts = session_facts(s, importer, index, folder)
    summary = summary_row(s, importer, model, index, facts, len(steps), len(corrections))
    metadata = {
        **{k: v if isinstance(v, str) else json.dumps(v, sort_keys=True) for k, v in facts.items()},
        "theta0": json.dumps(summary["theta0"]),
        "theta_star": json.dumps(summary["theta_star"]),
        "theta_final": json.dumps(summary["theta_final"]),
        "feature_names": json.dumps(summary["feature_names"]),
        "duration_s": json.dumps(summary["duration_s"]),
        "format_version": FORMAT_VERSION,
        "phri_data_version": phri_data.__version__,
    }
    config = {"importer": importer.name, "session_id": s.session_id, **facts}
    return BuiltSession(
        session_id=s.session_id,
        steps=steps,
        plans=plans,
        thetas=thetas,
        events=events,
        corrections=corrections,
        summary=summary,
        metadata=dict(sorted(metadata.items())),
        config_json=json.dumps(config, sort_keys=True).encode(),
    )


def write_session(
    built: BuiltSession,
    dataset_dir: Path,
    kinematics: ArmKinematics,
    faults: Faults = NO_FAULTS,
) -> dict[str, str]:
    """Write ``sessions/<id>.mcap`` (via a temporary name, renamed when complete) and
    ``tables/steps/<id>.parquet``; returns {relative path: sha256}. On any error both are
    removed, so nothing partial is left under the session id. ``faults``: the write stages
    (`phri_data.faults`)."""
    sid = built.session_id
    mcap_rel, steps_rel = f"sessions/{sid}.mcap", f"tables/steps/{sid}.parquet"
    final = dataset_dir / mcap_rel
    tmp = temporary_path(final)
    try:
        with SessionMcapWriter(
            tmp,
            urdf=urdf_text(),
            joint_names=JOINT_NAMES,
            joint_origins=kinematics.joint_origins,
            metadata=built.metadata,
            config_json=built.config_json,
            tf_decimation=1,
            kinematics=kinematics,
            faults=faults,
        ) as writer:
            writer.write_steps(built.steps)
            for plan in built.plans:
                writer.write_plan(plan)
            for theta in built.thetas:
                writer.write_theta(theta)
            for event in built.events:
                writer.write_event(event)
        faults.reach(Stage.BEFORE_RENAME, final)
        os.replace(tmp, final)
        faults.reach(Stage.AFTER_RENAME, final)
        fsync_dir(final.parent)
        write_steps_table(dataset_dir / steps_rel, sid, [built.steps], faults)
    except BaseException:
        tmp.unlink(missing_ok=True)
        final.unlink(missing_ok=True)
        (dataset_dir / steps_rel).unlink(missing_ok=True)
        raise
    return {rel: sha256_file(dataset_dir / rel) for rel in (mcap_rel, steps_rel)}


def session_rows(built: BuiltSession) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """(corrections.parquet rows, plans.parquet rows) of a built session."""
    return correction_rows(built.session_id, built.corrections), plan_rows(
        built.session_id, built.plans
    )


# --------------------------------------------------------------------------- pieces


def _interp_rows(t_rows: NDArray[np.int64], t_known: NDArray[np.int64], values: Array) -> Array:
    """values (n, 7) known at t_known, at every row time (linear, held at the ends; exact at
    the known times)."""
    out = np.empty((len(t_rows), values.shape[1]))
    for j in range(values.shape[1]):
        out[:, j] = np.interp(t_rows, t_known, values[:, j])
    out[np.searchsorted(t_rows, t_known)] = values
    return out


def _steps(s: StudySession, kin: ArmKinematics) -> StepBlock:
    t_track, t_force = to_ns(s.tracked_t_s), to_ns(s.force_t_s)
    t_rows = np.union1d(t_track, t_force)
    q_track = study_to_urdf(s.tracked_q_study_rad)
    qd_track = np.gradient(q_track, np.asarray(s.tracked_t_s, dtype=np.float64), axis=0)
    q = _interp_rows(t_rows, t_track, q_track)
    tau = np.zeros((len(t_rows), 7))
    tau[np.searchsorted(t_rows, t_force)] = STUDY_TORQUE_SIGN * s.force_tau_Nm
    pos, rot = kin.ee_poses_batched(q)
    zeros = np.zeros((len(t_rows), 7))
    return StepBlock(
        t_ns=t_rows,
        q_rad=q,
        qd_rad_s=_interp_rows(t_rows, t_track, qd_track),
        tau_cmd_Nm=zeros,
        ee_pos_world_m=pos,
        ee_quat_world_xyzw=Rotation.from_matrix(rot).as_quat(),
        wrench_ee_N=np.zeros((len(t_rows), 6)),
        tau_human_Nm=tau,
    )


def _theta_at(theta_t_ns: NDArray[np.int64], theta: Array, t_ns: int) -> Array:
    """The logged θ in force at t_ns (the last row at or before it; the first row before)."""
    if len(theta) == 0:
        return np.zeros(0)
    k = max(int(np.searchsorted(theta_t_ns, t_ns, side="right")) - 1, 0)
    return np.array(theta[k], dtype=np.float64)


def _plan(p: Any, kin: ArmKinematics, s: StudySession, theta_t_ns: NDArray[np.int64]) -> PlanRecord:
    waypoints = study_to_urdf(p.waypoints_study_rad)
    t_ns = int(to_ns(np.array([p.t_s]))[0])
    return PlanRecord(
        t_ns=t_ns,
        kind=p.kind,
        waypoints_rad=waypoints,
        waypoint_t_ns=to_ns(np.linspace(0.0, p.duration_s, len(waypoints))),
        ee_path_world_m=kin.ee_positions(waypoints),
        theta=_theta_at(theta_t_ns, s.theta, t_ns),
    )


def _corrections(s: StudySession, theta_t_ns: NDArray[np.int64]) -> list[CorrectionRecord]:
    t = np.asarray(s.force_t_s, dtype=np.float64)
    if t.size == 0:
        return []
    breaks = np.flatnonzero(np.diff(t) > CORRECTION_GAP_S) + 1
    out = []
    for k, (lo, hi) in enumerate(zip([0, *breaks], [*breaks, t.size], strict=True)):
        tau = s.force_tau_Nm[lo:hi]
        start = max(int(to_ns(t[lo : lo + 1] - SAMPLE_PERIOD_S)[0]), 0)
        end = int(to_ns(t[hi - 1 : hi])[0])
        out.append(
            CorrectionRecord(
                index=k,
                t_start_ns=start,
                t_end_ns=end,
                n_samples=hi - lo,
                effort_l2_Nm=metrics.effort_l2_Nm(tau),
                effort_abs_Nm=metrics.effort_abs_Nm(tau),
                effort_force_Ns=0.0,
                peak_force_N=0.0,
                theta_before=_theta_at(theta_t_ns, s.theta, start - 1),
                theta_after=_theta_at(theta_t_ns, s.theta, end + round(SAMPLE_PERIOD_S * 1e9)),
            )
        )
    return out


def _events(
    s: StudySession,
    corrections: list[CorrectionRecord],
    theta_t_ns: NDArray[np.int64],
    kin: ArmKinematics,
    task: Task,
) -> list[EventRecord]:
    events = []
    for c in corrections:
        events.append(EventRecord(c.t_start_ns, "correction_start", {"index": c.index}))
        events.append(EventRecord(c.t_end_ns, "correction_end", {"index": c.index}))
    for k, t in enumerate(theta_t_ns.tolist()):
        if t > 0:
            events.append(EventRecord(int(t), "replan", {"weight_update": k}))
    t_end = int(to_ns(s.tracked_t_s[-1:])[0])
    q_end = study_to_urdf(s.tracked_q_study_rad[-1])
    goal = kin.ee_position(np.asarray(task.goal_q_rad, dtype=np.float64))
    err = float(np.linalg.norm(kin.ee_position(q_end) - goal))
    if err <= GOAL_TOLERANCE_M:
        events.append(EventRecord(t_end, "goal_reached", {"ee_error_m": err}))
    t_last = max([t_end, *(e.t_ns for e in events)])
    events.append(EventRecord(t_last, "session_end", {"ee_error_m": err}))
    order = {"correction_end": 0, "replan": 1, "correction_start": 2, "goal_reached": 3}
    return sorted(events, key=lambda e: (e.t_ns, order.get(e.kind, 4)))
