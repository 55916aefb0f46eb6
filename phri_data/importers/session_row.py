"""The ``tables/sessions.parquet`` row and the metadata facts of an imported session.

Summary row (docs/metrics.md columns, definitions of `phri_data.metrics`):
effort_l2_Nm / effort_abs_Nm over the interaction samples; interaction_time_s = number of
interaction samples × 0.1 s (the study's sample period); task_cost (sum of the task features)
and efficiency_cost over *every* tracked sample, summed excluding the first — the study's own
convention, which reproduces its numbers; regret = θ*ᵀΦ(ξ_exec) − θ*ᵀΦ(ξ*) with ξ_exec the
executed path resampled at the task's number of waypoints evenly over its own duration (so
that it is comparable with the 31-waypoint plans); final_regret, θ errors, weight path and undo
count from the logged weight history by `phri_data.evaluators.replay.theta_scores`, exactly as
replay scores a learner. effort_force_Ns is null (no force was logged). Reference sessions have
no weights: their θ columns and θ metrics are null.

Facts (`session_facts`, JSON-able): ids, the study and its citation, role, participant, study
task, method and condition name, attempt, the learner standing for the condition, the source
files (relative to the study folder) with their sha256, the time axis, sample counts and the
importer's own facts (quirks applied). They fill the MCAP Metadata record ``session`` (values
as JSON text), its ``config.json`` attachment and the row's ``human_params_json`` (the "human"
of a real session is the participant). ``config_json`` is null: a real session cannot be
re-simulated (closed-loop evaluation refuses it).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

import numpy as np

from phri_data import metrics
from phri_data.evaluators.replay import theta_scores
from phri_data.importers.base import PARTICIPANT, StudyImporter, StudySession
from phri_data.robot.description import study_to_urdf
from phri_data.store.manifest import sha256_file

if TYPE_CHECKING:
    from phri_data.importers.task_model import TaskModel

SAMPLE_PERIOD_S: Final = 0.1
"""Period of one logged interaction sample (the studies' 10 Hz torque log)."""
TORQUE_CONVENTION: Final = "tau_human_Nm = -(logged torque): the applied, not the sensed, torque"
TIME_AXIS: Final = (
    "t = 0 is the study's path start (the origin of every time column); t_ns = round(t_s*1e3) ms"
)


def session_facts(
    s: StudySession, importer: StudyImporter, index: int, folder: Path
) -> dict[str, Any]:
    """Study facts (metadata record, config attachment, sessions.parquet human_params_json)."""
    key = s.key
    sources = {rel: sha256_file(folder / rel) for rel in s.source_files}
    return {
        "session_id": s.session_id,
        "index": index,
        "source": importer.name,
        "study": importer.study,
        "citation": importer.citation,
        "role": s.role,
        "human": s.role,
        "participant": None if key is None else key.participant,
        "task": s.task,
        "method": s.method,
        "condition": s.condition,
        "attempt": None if s.key is None else s.key.attempt,
        "learner": s.learner,
        "source_files": sources,
        "time_axis": TIME_AXIS,
        "torque_convention": TORQUE_CONVENTION,
        "n_tracked_samples": len(s.tracked_t_s),
        "n_interaction_samples": len(s.force_t_s),
        **dict(s.facts),
    }


def summary_row(
    s: StudySession,
    importer: StudyImporter,
    model: TaskModel,
    index: int,
    facts: dict[str, Any],
    n_steps: int,
    n_corrections: int,
) -> dict[str, Any]:
    task, ctx = model.task, model.context
    star = np.asarray(task.theta_star, dtype=np.float64)
    q_track = study_to_urdf(s.tracked_q_study_rad)
    phi_track = ctx.features(q_track)
    t = np.asarray(s.tracked_t_s, dtype=np.float64)
    grid = np.linspace(t[0], t[-1], task.n_waypoints)
    xi_exec = np.stack([np.interp(grid, t, q_track[:, j]) for j in range(7)], axis=1)
    tau = np.asarray(s.force_tau_Nm, dtype=np.float64).reshape(-1, 7)
    scores: dict[str, Any] = dict.fromkeys(
        ("final_regret", "theta_angle_rad", "theta_l2", "weight_path", "undo_count")
    )
    theta_final = None
    if s.role == PARTICIPANT:
        scores = theta_scores(ctx, np.asarray(s.theta, dtype=np.float64), star)
        theta_final = [float(v) for v in s.theta[-1]]
    human_params = {k: facts[k] for k in facts if k not in ("session_id", "index", "task")}
    return {
        "session_id": s.session_id,
        "index": index,
        "seed": 0,
        "task": task.name,
        "learner": s.learner,
        "human": s.role,
        "participant": None if s.key is None else f"{importer.prefix}-p{s.key.participant:02d}",
        "study": importer.prefix,
        "condition": s.method,
        "attempt": None if s.key is None else s.key.attempt,
        "human_params_json": json.dumps(human_params, sort_keys=True),
        "config_json": None,
        "feature_names": list(task.feature_names),
        "theta0": [float(v) for v in task.theta0],
        "theta_star": [float(v) for v in star],
        "theta_final": theta_final,
        "duration_s": float(t[-1]),
        "n_steps": n_steps,
        "source": importer.name,
        "effort_l2_Nm": metrics.effort_l2_Nm(tau),
        "effort_abs_Nm": metrics.effort_abs_Nm(tau),
        "effort_force_Ns": None,
        "interaction_time_s": metrics.interaction_time_s(len(tau), SAMPLE_PERIOD_S),
        "n_corrections": n_corrections,
        "task_cost": float(phi_track[1:].sum()),
        "efficiency_cost": float(phi_track[0]),
        "regret": metrics.regret(star, ctx.features(xi_exec), model.phi_optimal),
        **scores,
    }
