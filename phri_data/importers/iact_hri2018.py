"""``iact-hri2018``: the HRI 2018 Jaco study logs (Bajcsy, Losey, O'Malley, Dragan, "Learning
from Physical Human Corrections, One Feature at a Time", HRI 2018; ``abajcsy/iact_control``
branch ``icra2017``, folder ``src/data/experimental``; Python-2 pickles converted to plain
files without any other change).

Layout: ``<kind>/<kind><P><T><M><k>.<ext>`` for 12 participants. Mapping onto phri-data:

* tasks: T = 1 (one feature to correct: distance to the table) -> registered task
  ``hri-table`` (same start and goal as CoRL 2017 task 2); T = 2 (two features: cup
  orientation and table distance) -> registered task ``cup-table``. The robot learned the cup
  *and* the table weight in both, so both tasks have both features (`phri_data.tasks.study`);
* methods: A = update all features -> learner ``map``; B = update one feature at a time (the
  largest normalised change) -> learner ``map-onefeat``.

Quirks of the files, all handled here:

* **file names**: the task is the single digit before the method letter and the participant is
  *every* digit before it (``force101B2`` = participant 10, task 1, method B, attempt 2).
* ``force/*.csv``, ``tracked/*.csv``: column-major, one sample per line, N×8 (time, then 7
  torques in N·m or 7 joint angles in rad); ``weights/*.csv``: N×3 (time, w_cup, w_table);
  ``deformed/*.csv``: waypoints × 7 joint angles.
* **samples logged twice**: for participants 0–7 every interaction sample in ``force/`` was
  logged twice (consecutive rows, identical torques, ~25 µs apart); the study counted every
  other row, and so does the importer (rows 1, 3, 5, ... are kept, after checking that each
  dropped row repeats the torques of the row before it). ``tracked/`` is not affected.
* ``weights/`` has no initial row: θ0 = 0 at t = 0 is prepended, like the efficiency weight 1.
  Both tasks log *both* weights (the robot's hypothesis space was cup + table in both), so
  θ = [1, w_cup, w_table] in both; the last logged pair is also kept in the facts
  (``study_weights_final``).
* ``replanned/*.json``: ``{"<time s>": [[q1..q7] per waypoint] or null}`` — every replan of the
  session (``"0.0"`` = the original plan); a null entry (a replan the study logged without a
  plan) is skipped. Plans have 4 waypoints spread evenly over the 20 s plan (``self.T = 20.0``,
  pid_trajopt.py line 148 of branch icra2017). ``deformed/*.csv``
  is the last deformed plan, placed at the time of the last replan.
* files in ``replanned/`` other than ``*.json`` (``replanned01A1.csv`` is an empty leftover of
  the conversion) are ignored and reported.
* Every time column counts seconds from the moment the robot reached the start of the path.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any, Final

import numpy as np

from phri_data.importers.base import (
    PARTICIPANT,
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
    Matrix,
    SessionKey,
    StudyLogError,
    check_increasing,
    read_json,
    read_matrix,
)
from phri_data.tasks import TASKS

NAME: Final = "iact-hri2018"
KINDS: Final = ("force", "tracked", "deformed", "weights", "replanned")
REQUIRED: Final = ("force", "tracked", "weights")
EXTENSIONS: Final = {**dict.fromkeys(KINDS, ".csv"), "replanned": ".json"}
PATTERN: Final = re.compile(r"(\d+)(\d)([AB])(\d+)")
TASK_NAMES: Final = {1: "hri-table", 2: "cup-table"}
LEARNER_OF_METHOD: Final = {"A": "map", "B": "map-onefeat"}
CONDITION_NAMES: Final = {
    "A": "online learning, all features updated",
    "B": "online learning, one feature at a time (largest normalised change)",
}
WEIGHT_NAMES: Final = ("cup", "table")
"""Columns 2 and 3 of ``weights/*.csv``."""
DOUBLE_LOGGED_PARTICIPANTS: Final = range(0, 8)
PLAN_DURATION_S: Final = 20.0

PREFIX: Final = "hri2018"
"""The study's id in session ids, participant ids and the ``study`` column."""


def session_id(key: SessionKey) -> str:
    """``hri2018-p<PP>-<task>-<M><k>``, e.g. ``hri2018-p10-hri-table-B2``."""
    return study_session_id(PREFIX, key, TASK_NAMES)


class IactHri2018:
    """Importer of the HRI 2018 logs (see the module docstring)."""

    name = NAME
    prefix = PREFIX
    study = "HRI 2018"
    citation = (
        "Bajcsy, Losey, O'Malley, Dragan. Learning from Physical Human Corrections, One "
        "Feature at a Time. HRI 2018"
    )

    def find_sessions(self, folder: Path) -> Discovery:
        return scan_folder(folder, KINDS, PATTERN, session_id, EXTENSIONS, TASK_NAMES)

    def read_session(self, folder: Path, entry: SessionFiles) -> StudySession:
        key = entry.key
        if key is None:
            raise StudyLogError(f"{folder}: session {entry.session_id} has no key")
        stem = f"{key.participant}{key.task}{key.method}{key.attempt}"
        path = {k: require_file(folder, entry, k, f"{k}/{k}{stem}.csv") for k in REQUIRED}
        tracked = read_matrix(path["tracked"], 8)
        check_increasing(path["tracked"], "column 1 (time)", tracked.values[:, 0])
        force, logged_rows = _force(path["force"], key.participant)
        check_increasing(path["force"], "column 1 (time)", force.values[:, 0])
        weights = read_matrix(path["weights"], 3)
        check_increasing(path["weights"], "column 1 (time)", weights.values[:, 0], min_step_ms=0)
        task = TASKS.get(TASK_NAMES[key.task])
        columns = [WEIGHT_NAMES.index(f) for f in task.feature_names[1:]]
        theta_t, theta = theta_history(
            weights.values[:, 0], weights.values[:, 1:][:, columns], task.theta0
        )
        plans = []
        if "replanned" in entry.files:
            plans += _replans(folder, folder / entry.files["replanned"])
        if "deformed" in entry.files:
            t_last = max([p.t_s for p in plans], default=0.0)
            plans.append(_deformed(folder, folder / entry.files["deformed"], t_last))
        facts: dict[str, Any] = {
            "study_task": key.task,
            "study_weight_names": list(WEIGHT_NAMES),
            "study_weights_final": [float(v) for v in weights.values[-1, 1:]],
            "force_rows_logged": logged_rows,
            "force_rows_used": len(force.values),
        }
        if key.participant in DOUBLE_LOGGED_PARTICIPANTS:
            facts["quirk"] = "force samples logged twice; every other row used (as the study)"
        return StudySession(
            session_id=entry.session_id,
            key=key,
            role=PARTICIPANT,
            task=task.name,
            learner=LEARNER_OF_METHOD[key.method],
            method=key.method,
            condition=CONDITION_NAMES[key.method],
            tracked_t_s=tracked.values[:, 0],
            tracked_q_study_rad=tracked.values[:, 1:],
            force_t_s=force.values[:, 0],
            force_tau_Nm=force.values[:, 1:],
            theta_t_s=theta_t,
            theta=theta,
            plans=tuple(plans),
            source_files=tuple(entry.files.values()),
            facts=facts,
        )


def _force(path: Path, participant: int) -> tuple[Matrix, int]:
    """The interaction samples of a force file (every other row for participants 0–7) and the
    number of rows logged."""
    table = read_matrix(path, 8)
    n = len(table.values)
    if participant not in DOUBLE_LOGGED_PARTICIPANTS:
        return table, n
    if n % 2:
        raise StudyLogError(
            f"{path}:{n}: {n} rows; participants 0-7 logged every sample twice, so the "
            "count must be even (truncated file?)"
        )
    kept, repeat = table.values[0::2], table.values[1::2]
    differs = np.flatnonzero(np.any(kept[:, 1:] != repeat[:, 1:], axis=1))
    if differs.size:
        line = int(table.lines[1::2][differs[0]])
        raise StudyLogError(
            f"{path}:{line}: torques differ from line {line - 1}; participants 0-7 logged "
            "every sample twice (consecutive identical rows)"
        )
    return Matrix(path=path, values=kept, lines=table.lines[0::2]), n


def _replans(folder: Path, path: Path) -> list[LoggedPlan]:
    logged = read_json(path)
    if not isinstance(logged, dict):
        raise StudyLogError(f"{path}:1: expected a JSON object {{time: waypoints}}")
    rel = path.relative_to(folder).as_posix()
    plans = []
    for key, value in logged.items():
        try:
            t_s = float(key)
        except ValueError:
            raise StudyLogError(f"{path}: key {key!r} is not a time in s") from None
        if value is None:
            continue
        try:
            waypoints = np.asarray(value, dtype=np.float64)
        except (TypeError, ValueError):
            raise StudyLogError(f"{path}: plan at {key!r} is not a list of numbers") from None
        if waypoints.ndim != 2 or waypoints.shape[1] != 7 or len(waypoints) < 2:
            raise StudyLogError(
                f"{path}: plan at {key!r} has shape {waypoints.shape}, expected (W >= 2, 7)"
            )
        if not (np.isfinite(waypoints).all() and np.isfinite(t_s) and t_s >= 0):
            raise StudyLogError(f"{path}: plan at {key!r} holds a non-finite number")
        plans.append(LoggedPlan(t_s, "planned", waypoints, PLAN_DURATION_S, rel))
    plans.sort(key=lambda p: p.t_s)
    return plans


def _deformed(folder: Path, path: Path, t_s: float) -> LoggedPlan:
    table = read_matrix(path, 7)
    if len(table.values) < 2:
        raise StudyLogError(f"{path}:1: a plan needs >= 2 waypoints, got {len(table.values)}")
    rel = path.relative_to(folder).as_posix()
    return LoggedPlan(t_s, "deformed", table.values, PLAN_DURATION_S, rel)
