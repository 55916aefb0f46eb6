"""Learning from every kind of feedback: regret against the number of feedback events.

Each `Condition` is a learner with its settings under a session protocol
(`phri_data.recorders.protocol`): corrections only (``map``, ``qmdp``, ``rrc``), comparisons only
(``rrc`` asking random or actively chosen queries), corrections then comparisons, corrections
with e-stops. Every condition meets the same simulated participants (session ``i`` of seed ``s``
is the same person whatever the learner and protocol, `phri_data.recorders.config`): a paired
design. Sessions run closed loop in memory (`run_session(config, None)`, no file written).

A session's feedback events are its corrections and its comparison answers, demonstrations and
e-stops, in time order of their start (a correction's first sample; a record's
`feedback_time_ns`). θ̂ after k events is the estimate in force just before event k+1 starts
(after the last event: the session's final θ̂); k = 0 is the estimate before any feedback.
Each is scored like ``final_regret`` (docs/metrics.md): regret θ*ᵀΦ(ξ(θ̂)) − θ*ᵀΦ(ξ*) of
the plan from the task's start under θ̂, and the angle between θ̂ and θ*. A participant who
gave fewer than K events keeps their last estimate up to K (`per_event_rows`), so every curve
averages the same participants.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from phri_data import metrics
from phri_data.errors import ConfigError, EvaluationError
from phri_data.evaluators.outputs import check_fresh_out_dir
from phri_data.evaluators.replay import memoized_full_plans
from phri_data.executors import MAX_JOBS, make_executor
from phri_data.recorders.config import (
    RecordConfig,
    SessionConfig,
    check_count,
    check_duration,
    simulated_participant,
)
from phri_data.recorders.limits import MAX_FEEDBACK_EVENTS, MAX_SEED, MAX_SESSIONS
from phri_data.recorders.protocol_spec import MAX_QUERIES
from phri_data.schema.feedback import feedback_kind, feedback_time_ns

Array = NDArray[np.float64]
ProgressCallback = Callable[[int, int], None]
DEFAULT_HUMAN: Final = "corl2017"
"""The experiment's simulated participants: the human fitted to the CoRL 2017 study."""


@dataclass(frozen=True)
class Condition:
    """One arm of the experiment: `learner` with `learner_params` under `protocol`."""

    name: str
    learner: str
    protocol: str
    learner_params: tuple[tuple[str, str], ...] = ()


def default_conditions(queries: int) -> tuple[Condition, ...]:
    """The issue's conditions, with `queries` comparison queries where a protocol asks them."""
    return (
        Condition("map: corrections", "map", "corrections"),
        Condition("qmdp: corrections", "qmdp", "corrections"),
        Condition("rrc: corrections", "rrc", "corrections"),
        Condition(
            "rrc: comparisons (random)", "rrc", f"comparisons:{queries}", (("query", "random"),)
        ),
        Condition(
            "rrc: comparisons (active)", "rrc", f"comparisons:{queries}", (("query", "info-gain"),)
        ),
        Condition("rrc: corrections + comparisons", "rrc", f"corrections+comparisons:{queries}"),
        Condition("rrc: corrections + e-stops", "rrc", "corrections+estop"),
    )


@dataclass(frozen=True)
class ExperimentJob:
    """One participant's session (`config`, its protocol and learner those of `condition`)."""

    condition: Condition
    config: SessionConfig


CURVE_COLUMNS: Final = (
    "condition",
    "task",
    "participant",
    "events",
    "kind",
    "t_s",
    "regret",
    "theta_angle_rad",
)
"""Columns of `session_curve` rows: ``events`` k (0 = before any feedback), the kind and
start time t_s (s, session time) of the k-th event ("" and 0.0 for k = 0), and the scores of
θ̂ after it."""


def jobs_for(
    conditions: Sequence[Condition],
    tasks: Sequence[str],
    participants: int,
    seed: int,
    human: str,
    duration_s: float | None = None,
) -> list[ExperimentJob]:
    """Every condition × task × participant, condition-major; a bad task, protocol or learner
    setting is a `PhriDataError` naming it, before any session runs."""
    from phri_data.learners.factory import make_learner
    from phri_data.tasks import TASKS

    for task in tasks:
        kind = TASKS.get(task).kind
        if kind != "objective":
            raise ConfigError(
                f"--tasks {task!r}: a {kind} task; the experiment runs on objective tasks "
                "(phri list tasks: cup, table, laptop, ...)"
            )
    jobs = []
    for cond in conditions:
        make_learner(cond.learner, dict(cond.learner_params))  # checks its settings
        for task in tasks:
            record = RecordConfig(
                task=task,
                learner=cond.learner,
                human=human,
                sessions=participants,
                seed=seed,
                duration_s=duration_s,
                learner_params=dict(cond.learner_params),
                protocol=cond.protocol,
            )
            jobs += [ExperimentJob(cond, config) for config in record.session_configs()]
    return jobs


def session_curve(job: ExperimentJob) -> list[dict[str, Any]]:
    """Run `job`'s session closed loop and score θ̂ after each of its feedback events."""
    from phri_data.recorders.session import run_session

    config = job.config
    run = run_session(config, None)
    if run.trace is None:
        raise EvaluationError(f"session {config.session_id}: the simulation produced no trace")
    events = sorted(
        [(c.t_start_ns, "correction") for c in run.trace.corrections]
        + [(feedback_time_ns(r), feedback_kind(r)) for r in run.feedback]
    )
    thetas = _estimates_after(run.trace.theta_t_ns, run.trace.theta, [t for t, _ in events])
    if not thetas:
        raise EvaluationError(
            f"condition {job.condition.name!r}: learner {config.learner!r} keeps no weight "
            "estimate to score"
        )
    context = memoized_full_plans(run.setup.context)
    theta_star = np.asarray(run.setup.task.theta_star, dtype=np.float64)
    phi_opt = context.features(run.setup.optimal.waypoints_rad)
    participant = simulated_participant(config)
    rows = []
    for k, theta in enumerate(thetas):
        t_ns, kind = events[k - 1] if k else (0, "")
        rows.append(
            {
                "condition": job.condition.name,
                "task": config.task,
                "participant": participant,
                "events": k,
                "kind": kind,
                "t_s": t_ns / 1e9,
                "regret": metrics.regret(theta_star, context.start_plan_features(theta), phi_opt),
                "theta_angle_rad": metrics.theta_angle_rad(theta, theta_star),
            }
        )
    return rows


def _estimates_after(
    change_t_ns: Sequence[int], theta: Sequence[Array], event_t_ns: Sequence[int]
) -> list[Array]:
    """θ̂ in force before the first event starts, then after each event (before the next one
    starts, `event_t_ns` sorted); an empty θ̂ history (a learner without weights) is ``[]``."""
    if not theta or any(th.size == 0 for th in theta):
        return []
    change = np.asarray(change_t_ns, dtype=np.int64)
    bounds = [*event_t_ns, None]
    out = []
    for end in bounds:
        upto = len(change) if end is None else int(np.searchsorted(change, end, side="left"))
        out.append(np.asarray(theta[max(upto - 1, 0)], dtype=np.float64))
    return out


def per_event_rows(rows: Sequence[dict[str, Any]], max_events: int) -> list[dict[str, Any]]:
    """`rows` with every participant's curve carried forward (their last θ̂) to `max_events`
    and cut there; carried rows have kind "" and the last event's time."""
    curves: dict[tuple[str, str, str], list[dict[str, Any]]] = {}
    for row in rows:
        curves.setdefault((row["condition"], row["task"], row["participant"]), []).append(row)
    out: list[dict[str, Any]] = []
    for mine in curves.values():
        mine = sorted(mine, key=lambda r: int(r["events"]))[: max_events + 1]
        last = mine[-1]
        mine += [{**last, "events": k, "kind": ""} for k in range(len(mine), max_events + 1)]
        out.extend(mine)
    return out


@dataclass
class ExperimentResult:
    """What `run_experiment` wrote: the per-participant curve rows and the files in `out_dir`."""

    out_dir: Path
    rows: list[dict[str, Any]]
    files: list[str]


def run_experiment(
    out_dir: str | Path,
    *,
    tasks: Sequence[str] = ("cup",),
    participants: int = 10,
    queries: int = 8,
    max_events: int = 10,
    seed: int = 0,
    human: str | None = None,
    conditions: Sequence[Condition] | None = None,
    duration_s: float | None = None,
    jobs: int = 1,
    executor: str = "process",
    overwrite: bool = False,
    progress: ProgressCallback | None = None,
) -> ExperimentResult:
    """Run every condition × task × participant closed loop and write the outputs of
    `phri_data.evaluators.feedback_report` into `out_dir` (new, empty, or with ``overwrite`` a
    previous experiment). The first condition is the paired tests' baseline; human: the
    participants' model (None: `DEFAULT_HUMAN`)."""
    from phri_data.evaluators.evaluate import check_names
    from phri_data.evaluators.feedback_report import MARKER, clear_experiment, write_experiment
    from phri_data.humans import HUMANS
    from phri_data.tasks import TASKS

    tasks = check_names("--tasks", tasks, TASKS, "task")
    human = DEFAULT_HUMAN if human is None else human
    check_count("participants", participants, 1, MAX_SESSIONS)
    check_count("queries", queries, 1, MAX_QUERIES)
    check_count("max-events", max_events, 1, MAX_FEEDBACK_EVENTS)
    check_count("seed", seed, 0, MAX_SEED)
    check_count("jobs", jobs, 1, MAX_JOBS)
    if duration_s is not None:
        check_duration("duration", duration_s)
    chosen = tuple(conditions) if conditions is not None else default_conditions(queries)
    HUMANS.get(human)
    plan = jobs_for(chosen, tasks, participants, seed, human, duration_s)
    runner = make_executor(executor, jobs)
    out = Path(out_dir)
    check_fresh_out_dir(out, overwrite, MARKER, "experiment")
    rows: list[dict[str, Any]] = []
    if progress:
        progress(0, len(plan))
    for done, curve in enumerate(runner.map_ordered(session_curve, plan), start=1):
        rows.extend(curve)
        if progress:
            progress(done, len(plan))
    rows = per_event_rows(rows, max_events)
    clear_experiment(out)
    out.mkdir(parents=True, exist_ok=True)
    facts = {
        "experiment": "feedback",
        "tasks": list(tasks),
        "participants": participants,
        "seed": seed,
        "human": human,
        "duration_s": duration_s,
        "queries": queries,
        "max_events": max_events,
        "conditions": [dataclasses.asdict(c) for c in chosen],
    }
    files = write_experiment(out, rows, tasks, max_events, facts)
    return ExperimentResult(out, rows, files)
