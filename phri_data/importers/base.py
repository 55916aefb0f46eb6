"""The `StudyImporter` protocol and what an importer hands to the shared session builder.

An importer knows one study's folder layout and file formats, nothing else: `find_sessions`
lists the sessions a folder holds (from file names alone), `read_session` parses one session's
files into a `StudySession` — still in the study's joint convention and time base. Everything
after that (the project twin's kinematics, the time axis, MCAP topics, Parquet rows, metrics)
is shared (`phri_data.importers.session`), so another study's format is one module
with one class, registered in `phri_data.importers.IMPORTERS`.

Roles: ``participant`` sessions are a person correcting the robot; ``reference`` sessions are
demonstrations without interaction (the CoRL 2017 "optimal" trajectories), stored with learner
``optimal`` and human ``reference`` and left out of replay evaluation.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final, Protocol

import numpy as np
from numpy.typing import NDArray

from phri_data.importers.csvlog import SessionKey, StudyLogError, parse_session_name

Array = NDArray[np.float64]

PARTICIPANT: Final = "participant"
REFERENCE: Final = "reference"
"""Values of the sessions table's ``human`` column for imported sessions (see module doc)."""
OPTIMAL_LEARNER: Final = "optimal"
"""``learner`` of a reference session (no learner: an optimal demonstration)."""


@dataclass(frozen=True)
class SessionFiles:
    """One session found in a study folder: its id, key, and the files of each kind that are
    present (kind -> path relative to the study folder, POSIX)."""

    session_id: str
    key: SessionKey | None
    files: Mapping[str, str]


@dataclass(frozen=True)
class Discovery:
    """What `StudyImporter.find_sessions` found: sessions (sorted by id), file names that do
    not parse (one `StudyLogError` message each, with the file) and ignored files (relative
    paths of files that are not part of the format, with the reason)."""

    sessions: tuple[SessionFiles, ...]
    problems: tuple[str, ...] = ()
    ignored: tuple[str, ...] = ()


@dataclass(frozen=True)
class LoggedPlan:
    """A plan the study robot logged: kind "planned" or "deformed", at session time t_s (s),
    joint waypoints (W, 7) in the study's joint convention (rad) spread evenly over the plan's
    duration_s, and the relative file it came from."""

    t_s: float
    kind: str
    waypoints_study_rad: Array
    duration_s: float
    source: str


@dataclass(frozen=True)
class StudySession:
    """One session as logged, in the study's convention (times in s from the study's own
    origin, joint angles in the study's joint convention, torques in N·m).

    tracked_t_s (N,), tracked_q_study_rad (N, 7): executed joint angles;
    force_t_s (M,), force_tau_Nm (M, 7): interaction samples (quirks already applied);
    theta_t_s (K,), theta (K, F): the robot's weight estimate in the task's feature order,
    cost form, efficiency weight included (θ0 at t = 0 first); plans: logged plans;
    facts: JSON-able study facts for the metadata (condition name, quirks applied, ...).
    """

    session_id: str
    key: SessionKey | None
    role: str
    task: str
    learner: str
    method: str
    condition: str
    tracked_t_s: Array
    tracked_q_study_rad: Array
    force_t_s: Array
    force_tau_Nm: Array
    theta_t_s: Array
    theta: Array
    plans: tuple[LoggedPlan, ...]
    source_files: tuple[str, ...]
    facts: Mapping[str, Any] = field(default_factory=dict)


class StudyImporter(Protocol):
    """One study's log format (see the module docstring)."""

    name: str
    """Registry name and the ``source`` of its sessions, e.g. ``"iact-corl2017"``."""
    study: str
    """Short study label, e.g. ``"CoRL 2017"``."""
    prefix: str
    """The study's id in session and participant ids and the ``study`` column, e.g.
    ``"corl2017"``."""
    citation: str
    """The paper the logs belong to."""

    def find_sessions(self, folder: Path) -> Discovery:
        """Every session of the study folder, from file names only (nothing is parsed)."""
        ...

    def read_session(self, folder: Path, entry: SessionFiles) -> StudySession:
        """Parse one session's files; `StudyLogError` naming file and line on bad content."""
        ...


def scan_folder(
    folder: Path,
    kinds: Sequence[str],
    pattern: re.Pattern[str],
    session_id: Any,
    extensions: Mapping[str, str],
    task_names: Mapping[int, str],
) -> Discovery:
    """Find sessions in ``folder/<kind>/<kind><...>.<ext>`` for every kind.

    `pattern` parses the part of a file name between kind and extension (see
    `parse_session_name`); `session_id(key)` names a session; `extensions` gives each kind's
    file extension (e.g. ".csv"); `task_names` maps the study's task numbers to task names.
    Files with another extension and hidden files are ignored; a name that does not parse, or
    names a task number outside `task_names`, is a problem. Raises if no kind folder exists.
    """
    if not folder.is_dir():
        raise StudyLogError(f"{folder}: study folder not found")
    present = [k for k in kinds if (folder / k).is_dir()]
    if not present:
        raise StudyLogError(
            f"{folder}: not a study log folder (none of the subfolders {', '.join(kinds)})"
        )
    files: dict[SessionKey, dict[str, str]] = {}
    problems: list[str] = []
    ignored: list[str] = []
    for kind in present:
        for path in sorted((folder / kind).iterdir()):
            rel = path.relative_to(folder).as_posix()
            if path.name.startswith(".") or not path.is_file():
                continue
            if path.suffix != extensions[kind]:
                ignored.append(f"{rel} (not a {extensions[kind]} file of {kind}/)")
                continue
            try:
                key = parse_session_name(path, kind, pattern)
            except StudyLogError as err:
                problems.append(str(err))
                continue
            if key.task not in task_names:
                problems.append(f"{path}: study task {key.task} is not one of {sorted(task_names)}")
                continue
            files.setdefault(key, {})[kind] = rel
    sessions = sorted(
        (SessionFiles(session_id(key), key, dict(sorted(f.items()))) for key, f in files.items()),
        key=lambda s: s.session_id,
    )
    return Discovery(sessions=tuple(sessions), problems=tuple(problems), ignored=tuple(ignored))


def study_session_id(prefix: str, key: SessionKey, task_names: Mapping[int, str]) -> str:
    """``<prefix>-p<PP>-<task>-<M><k>``, e.g. ``corl2017-p03-laptop-B2``."""
    task = task_names.get(key.task, f"task{key.task}")
    return f"{prefix}-p{key.participant:02d}-{task}-{key.method}{key.attempt}"


def require_file(folder: Path, entry: SessionFiles, kind: str, expected: str) -> Path:
    """The path of `entry`'s file of `kind`; StudyLogError naming the expected file if absent."""
    rel = entry.files.get(kind)
    if rel is None:
        raise StudyLogError(
            f"{folder / expected}: file is missing (session {entry.session_id} has "
            f"{', '.join(sorted(entry.files.values()))})"
        )
    return folder / rel


def theta_history(t_s: Array, task_weights: Array, theta0: Sequence[float]) -> tuple[Array, Array]:
    """(times (K,), θ (K, F)) with θ0 at t = 0 first and the efficiency weight θ0[0] prepended
    to each logged task-weight row (K-1 or K rows (.., F-1)); a logged row at t <= 1 ms replaces
    the θ0 row (CoRL 2017 logs its initial weight at t ≈ 0)."""
    w = np.asarray(task_weights, dtype=np.float64).reshape(len(t_s), -1)
    rows = np.hstack([np.full((len(w), 1), float(theta0[0])), w])
    times = np.asarray(t_s, dtype=np.float64)
    if times.size and times[0] <= 1e-3:
        return times, rows
    return np.concatenate([[0.0], times]), np.vstack([np.asarray(theta0, dtype=np.float64), rows])
