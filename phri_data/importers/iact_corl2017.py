"""``iact-corl2017``: the CoRL 2017 Jaco study logs (Bajcsy, Losey, O'Malley, Dragan, "Learning
Robot Objectives from Physical Human Interaction", CoRL 2017; ``abajcsy/iact_control`` branch
``master``, folder ``src/data/experimental``).

Layout: ``<kind>/<kind><P><T><M><k>.csv`` with participant P (one digit, 0–9), study task T
(0 familiarisation "distance to human", 1 cup orientation, 2 distance to table, 3 distance to
laptop), method M (A = impedance control, no learning; B = impedance + online learning) and
attempt k; plus ``task1.csv``..``task3.csv`` and ``jaco_dynamics.urdf`` at the top level.

Mapping onto phri-data:

* tasks: T = 0, 1, 2, 3 -> registered tasks ``human``, ``cup``, ``table``, ``laptop`` (the
  familiarisation task is imported too: its files exist for every participant);
* methods: A -> learner ``none``, B -> learner ``map`` (docs/learners.md: the study's conditions);
* ``task1.csv``..``task3.csv`` (the "optimal" demonstrations) -> one reference session per task,
  ``corl2017-optimal-<task>`` (learner ``optimal``, human ``reference``);
* ``jaco_dynamics.urdf`` is not read: every session is put on the project's JACO2 twin, whose
  kinematics match it within 1 mm (docs/simulation.md).

Quirks of the files, all handled here:

* **row-major CSV**: every line is ``name,v1,v2,...`` — a variable per line, a sample per
  column (`phri_data.importers.csvlog.read_row_major`); row names are checked.
* ``tracked/`` and ``task?.csv`` start with a header line ``total_trajT: <s>`` (the study's
  execution time, kept in the facts as ``total_traj_s``) before rows ``time``, ``j1``..``j7``.
* ``force/`` holds rows ``time``, ``tau_j1``..``tau_j7``: only the samples in which the study
  detected an interaction (its torques below threshold zeroed), ~10 Hz; every column is one
  interaction sample of 0.1 s.
* ``weights/`` holds rows ``time``, ``weights``: the task-feature weight after every update,
  starting with the initial 0 at t ≈ 0 (condition A: that single entry). The efficiency weight
  (fixed at 1) is not logged and is prepended.
* **short weights rows**: 16 ``weights/`` files end inside their ``weights`` row (no final
  newline; the row is 1–22 values shorter than ``time``). This is not truncation: in each of
  them the first missing value belongs to a time t ≥ 13 s, where the study's update made no
  change — ``deform`` returns ``(None, None)`` once ``curr_waypt_idx + 1 + n > num_waypts``
  (``src/trajopt_planner.py`` line 469, branch ``master``: int(t / 0.5) + 1 + 5 > 31 from
  t = 13 s on), so ``learnWeights`` returned None, ``update_weights`` logged None
  (``src/pid_trajopt.py`` lines 305-310), and ``save_weights`` raised on ``'%f' % None``
  after writing the ``time`` row and the values before it (``src/experiment_utils.py``
  lines 837-845). Values after that first None are lost; past the end of the plan only a
  sample hit by the replan-versus-index race (``replan`` resets ``curr_waypt_idx`` to 0,
  trajopt_planner.py line 493) could still change the weight, so the last value present is
  taken as the study robot's final weight. (Values before it may lie past 13 s too, e.g.
  ``weights10B1`` at 13.3 s and ``weights40B2`` at 17.9 s, presumably such race samples.)
  The values present are paired with the first times (every one is a complete ``%f``
  number; a cut-off last number would be dropped) and the facts record
  ``weights_cut_values``. Only this form is accepted, and only in ``weights/``.
* ``original/`` and ``deformed/`` hold rows ``j0``..``j6`` (joints) with one column per waypoint:
  the original plan (t = 0) and the last deformed plan (condition B only; placed at the time of
  the last weight update). Both have 4 waypoints spread evenly over the 15 s plan.
* Every time column counts seconds from the moment the robot reached the start of the path
  (the study's ``path_start_T``), the common origin of all files of a session.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Final

import numpy as np

from phri_data.importers.base import (
    OPTIMAL_LEARNER,
    PARTICIPANT,
    REFERENCE,
    Discovery,
    LoggedPlan,
    SessionFiles,
    StudySession,
    require_file,
    scan_folder,
    study_session_id,
    theta_history,
)
from phri_data.importers.csvlog import (
    SessionKey,
    StudyLogError,
    check_increasing,
    read_row_major,
)
from phri_data.tasks import TASKS

NAME: Final = "iact-corl2017"
KINDS: Final = ("force", "tracked", "original", "deformed", "weights")
REQUIRED: Final = ("force", "tracked", "original", "weights")
"""Files every session has; ``deformed`` exists for condition B only."""
PATTERN: Final = re.compile(r"(\d)(\d)([AB])(\d+)")
TASK_NAMES: Final = {0: "human", 1: "cup", 2: "table", 3: "laptop"}
LEARNER_OF_METHOD: Final = {"A": "none", "B": "map"}
CONDITION_NAMES: Final = {
    "A": "impedance control, no learning",
    "B": "impedance control + online learning of the objective",
}
REFERENCE_TASKS: Final = {1: "cup", 2: "table", 3: "laptop"}
TRACK_ROWS: Final = ("time", *(f"j{i}" for i in range(1, 8)))
FORCE_ROWS: Final = ("time", *(f"tau_j{i}" for i in range(1, 8)))
PLAN_ROWS: Final = tuple(f"j{i}" for i in range(7))
WEIGHT_ROWS: Final = ("time", "weights")
PLAN_DURATION_S: Final = 15.0

PREFIX: Final = "corl2017"
"""The study's id in session ids, participant ids and the ``study`` column."""


def session_id(key: SessionKey) -> str:
    """``corl2017-p<PP>-<task>-<M><k>``, e.g. ``corl2017-p03-laptop-B2``."""
    return study_session_id(PREFIX, key, TASK_NAMES)


class IactCorl2017:
    """Importer of the CoRL 2017 logs (see the module docstring)."""

    name = NAME
    prefix = PREFIX
    study = "CoRL 2017"
    citation = (
        "Bajcsy, Losey, O'Malley, Dragan. Learning Robot Objectives from Physical Human "
        "Interaction. CoRL 2017 (PMLR 78)"
    )

    def find_sessions(self, folder: Path) -> Discovery:
        extensions = dict.fromkeys(KINDS, ".csv")
        found = scan_folder(folder, KINDS, PATTERN, session_id, extensions, TASK_NAMES)
        references = [
            SessionFiles(f"corl2017-optimal-{name}", None, {"reference": f"task{t}.csv"})
            for t, name in REFERENCE_TASKS.items()
            if (folder / f"task{t}.csv").is_file()
        ]
        ignored = list(found.ignored)
        if (folder / "jaco_dynamics.urdf").is_file():
            ignored.append("jaco_dynamics.urdf (the project's JACO2 twin is used)")
        return Discovery(
            sessions=tuple(sorted([*found.sessions, *references], key=lambda s: s.session_id)),
            problems=found.problems,
            ignored=tuple(ignored),
        )

    def read_session(self, folder: Path, entry: SessionFiles) -> StudySession:
        if entry.key is None:
            return self._read_reference(folder, entry)
        key = entry.key
        stem = f"{key.participant}{key.task}{key.method}{key.attempt}.csv"
        path = {
            kind: require_file(folder, entry, kind, f"{kind}/{kind}{stem}") for kind in REQUIRED
        }
        tracked_t, tracked_q, total = _tracked(path["tracked"])
        force = read_row_major(path["force"], FORCE_ROWS)
        check_increasing(path["force"], f"line {force.lines['time']} (time)", force.rows["time"])
        weights = read_row_major(path["weights"], WEIGHT_ROWS, allow_cut_last_row=True)
        w_line = f"line {weights.lines['time']} (time)"
        check_increasing(path["weights"], w_line, weights.rows["time"], min_step_ms=0)
        task = TASKS.get(TASK_NAMES[key.task])
        w = weights.rows["weights"]
        theta_t, theta = theta_history(weights.rows["time"][: w.size], w, task.theta0)
        plans = [_plan(folder, path["original"], 0.0, "planned")]
        if "deformed" in entry.files:
            plans.append(_plan(folder, folder / entry.files["deformed"], theta_t[-1], "deformed"))
        return StudySession(
            session_id=entry.session_id,
            key=key,
            role=PARTICIPANT,
            task=task.name,
            learner=LEARNER_OF_METHOD[key.method],
            method=key.method,
            condition=CONDITION_NAMES[key.method],
            tracked_t_s=tracked_t,
            tracked_q_study_rad=tracked_q,
            force_t_s=force.rows["time"],
            force_tau_Nm=force.stack(FORCE_ROWS[1:]),
            theta_t_s=theta_t,
            theta=theta,
            plans=tuple(plans),
            source_files=tuple(entry.files.values()),
            facts={
                "total_traj_s": total,
                "study_task": key.task,
                **({"weights_cut_values": weights.cut_values} if weights.cut_values else {}),
            },
        )

    def _read_reference(self, folder: Path, entry: SessionFiles) -> StudySession:
        rel = entry.files["reference"]
        t_id = int(rel[len("task")])
        task = TASKS.get(REFERENCE_TASKS[t_id])
        tracked_t, tracked_q, total = _tracked(folder / rel)
        return StudySession(
            session_id=entry.session_id,
            key=None,
            role=REFERENCE,
            task=task.name,
            learner=OPTIMAL_LEARNER,
            method=OPTIMAL_LEARNER,
            condition="optimal demonstration (reference, no interaction)",
            tracked_t_s=tracked_t,
            tracked_q_study_rad=tracked_q,
            force_t_s=np.empty(0),
            force_tau_Nm=np.empty((0, 7)),
            theta_t_s=np.empty(0),
            theta=np.empty((0, len(task.feature_names))),
            plans=(),
            source_files=(rel,),
            facts={"total_traj_s": total, "study_task": t_id},
        )


def _tracked(path: Path) -> tuple[np.ndarray, np.ndarray, float]:
    """(times (N,), joint angles (N, 7) study convention, total_trajT) of a tracked file."""
    table = read_row_major(path, TRACK_ROWS, header_keys=("total_trajT",))
    check_increasing(path, f"line {table.lines['time']} (time)", table.rows["time"])
    return table.rows["time"], table.stack(TRACK_ROWS[1:]), table.header["total_trajT"]


def _plan(folder: Path, path: Path, t_s: float, kind: str) -> LoggedPlan:
    table = read_row_major(path, PLAN_ROWS)
    if table.n_samples < 2:
        raise StudyLogError(f"{path}:1: a plan needs >= 2 waypoints, got {table.n_samples}")
    return LoggedPlan(
        t_s=float(t_s),
        kind=kind,
        waypoints_study_rad=table.stack(PLAN_ROWS),
        duration_s=PLAN_DURATION_S,
        source=path.relative_to(folder).as_posix(),
    )
