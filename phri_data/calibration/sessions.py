"""The behaviour of real sessions (an imported dataset) and of simulated ones (`behaviour`).

`real_sessions` picks the study sessions to fit or to compare with by the sessions.parquet
columns ``study``, ``condition`` and ``task`` (format 1.3.0) and computes each one's behaviour
from its rows: the logged interaction samples (steps rows with a nonzero torque), its rows of
corrections.parquet, its tracked EE path and its first plan in plans.parquet.

`simulate` runs one simulated session in memory (`run_session(config, None)`, nothing written)
and computes the same behaviour, plus the diagnostics of the simulated human that a real log
cannot give (`DIAGNOSTICS`). It is the executor's task function of a calibration.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from phri_data.calibration.behaviour import PATH_RATE_HZ, behaviour
from phri_data.datasets.reader import Dataset
from phri_data.errors import ConfigError, DatasetError

Array = NDArray[np.float64]

FORCE_LIMIT_FRACTION: Final = 0.98
"""A contact sample is "at the force limit" when ‖F_H‖ ≥ this × the human's max_force_N."""
DIAGNOSTICS: Final = ("at_force_limit_fraction", "theta_final")
"""Simulated only: the fraction of contact time at the force limit, the final task weight."""


@dataclass(frozen=True)
class RealSession:
    """One real session: id, task, participant, condition, the learner standing for the
    condition (sessions.parquet ``learner``) and its behaviour metrics."""

    session_id: str
    task: str
    participant: str
    condition: str
    learner: str
    metrics: dict[str, float]


def real_sessions(
    dataset: Dataset, *, condition: str | None, tasks: Sequence[str] | None = None
) -> list[RealSession]:
    """The participant sessions of `dataset` in `condition` (e.g. "A"; None: every condition),
    of `tasks` (None: every task they cover), in dataset order; ConfigError naming the dataset
    when none match."""
    from phri_data.store.tables import read_rows_table

    where = dataset.sessions_table
    rows = [e.row for e in dataset if e.row is not None]
    if rows and "condition" not in rows[0]:
        raise ConfigError(
            f"{where}: no 'condition' column (format before 1.3.0); import the study again"
        )
    picked = [
        r
        for r in rows
        if r.get("participant")
        and (condition is None or r.get("condition") == condition)
        and (tasks is None or r.get("task") in tasks)
    ]
    if not picked:
        conditions = sorted({str(r.get("condition")) for r in rows if r.get("participant")})
        raise ConfigError(
            f"{where}: no participant session"
            + ("" if condition is None else f" in condition {condition!r}")
            + (f" of tasks {', '.join(tasks)}" if tasks else "")
            + f" (conditions: {', '.join(conditions) or 'none'})"
        )
    corrections: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for c in read_rows_table(dataset.path / "tables" / "corrections.parquet"):
        corrections[str(c["session_id"])].append((c["t_start_ns"] / 1e9, c["t_end_ns"] / 1e9))
    first_plan: dict[str, Array] = {}
    for p in read_rows_table(dataset.path / "tables" / "plans.parquet"):
        first_plan.setdefault(str(p["session_id"]), np.asarray(p["ee_path_world_m"]))
    out = []
    for r in picked:
        sid = str(r["session_id"])
        if sid not in first_plan:
            raise DatasetError(f"{dataset.path / 'tables' / 'plans.parquet'}: no plan of {sid!r}")
        steps = dataset.steps(sid)
        tau = np.asarray(steps.tau_human_Nm, dtype=np.float64)
        t_s = np.asarray(steps.t_ns, dtype=np.float64) / 1e9
        metrics = behaviour(
            effort_l2_Nm=float(r["effort_l2_Nm"]),
            interaction_time_s=float(r["interaction_time_s"]),
            corrections_s=corrections.get(sid, []),
            interaction_tau_Nm=tau[np.any(tau != 0.0, axis=1)],
            ee_executed_world_m=resample_path(t_s, steps.ee_pos_world_m),
            ee_planned_world_m=first_plan[sid],
        )
        out.append(
            RealSession(
                sid,
                str(r["task"]),
                str(r["participant"]),
                str(r["condition"]),
                str(r["learner"]),
                metrics,
            )
        )
    return out


def metrics_by_task(
    sessions: Sequence[RealSession], tasks: Sequence[str]
) -> dict[str, list[dict[str, float]]]:
    """The behaviour metrics of `sessions`, grouped by task in the order of `tasks`."""
    return {t: [s.metrics for s in sessions if s.task == t] for t in tasks}


def resample_path(t_s: Array, points: Array, rate_hz: float = PATH_RATE_HZ) -> Array:
    """points (K, 3) at times t_s (K,), linearly interpolated on a grid of 1/rate_hz from t_s[0]."""
    t = np.asarray(t_s, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if t.size < 2:
        return p
    grid = np.arange(t[0], t[-1] + 1e-9, 1.0 / rate_hz)
    return np.stack([np.interp(grid, t, p[:, k]) for k in range(3)], axis=1)


@dataclass(frozen=True)
class SimulationJob:
    """One simulated session of a calibration: the human model and its parameters, the task,
    learner and profile, and the participant (seed, index) it meets."""

    task: str
    learner: str
    human: str
    overrides: tuple[tuple[str, float], ...]
    profile: str
    seed: int
    index: int
    learner_params: tuple[tuple[str, str], ...] = field(default=())


def simulate(job: SimulationJob) -> dict[str, Any]:
    """Run `job` in memory; its behaviour metrics and `DIAGNOSTICS` in one dict."""
    from phri_data import metrics as scores
    from phri_data.recorders.config import SessionConfig, simulation_arm
    from phri_data.recorders.session import run_session
    from phri_data.tasks import TASKS

    config = SessionConfig(
        session_id=f"calibration-{job.task}-{job.index:04d}",
        index=job.index,
        task=job.task,
        learner=job.learner,
        human=job.human,
        seed=job.seed,
        human_overrides=job.overrides,
        learner_params=job.learner_params,
        profile=job.profile,
        arm=simulation_arm(TASKS.get(job.task)),
    )
    run = run_session(config, None)
    trace = run.trace
    if trace is None:
        raise DatasetError(f"simulated session {config.session_id} produced no trace")
    tau = np.array(trace.sample_tau, dtype=np.float64).reshape(-1, 7)
    flags = np.array(trace.sample_interacting, dtype=bool)
    t_ns = np.concatenate([b.t_ns for b in run.steps])
    ee = np.concatenate([b.ee_pos_world_m for b in run.steps])
    force = np.linalg.norm(np.concatenate([b.wrench_ee_N[:, :3] for b in run.steps]), axis=1)
    contact = force > 0.0
    limit = FORCE_LIMIT_FRACTION * run.setup.human.params.max_force_N
    out: dict[str, Any] = behaviour(
        effort_l2_Nm=scores.effort_l2_Nm(tau[flags]),
        interaction_time_s=scores.interaction_time_s(int(flags.sum()), trace.sample_period_s),
        corrections_s=[(c.t_start_ns / 1e9, c.t_end_ns / 1e9) for c in trace.corrections],
        interaction_tau_Nm=tau[flags],
        ee_executed_world_m=resample_path(t_ns / 1e9, ee),
        ee_planned_world_m=trace.plans[0].ee_path_world_m,
    )
    out["at_force_limit_fraction"] = (
        float((force[contact] >= limit).mean()) if contact.any() else 0.0
    )
    theta = trace.theta[-1] if trace.theta else np.zeros(0)
    out["theta_final"] = float(theta[-1]) if theta.size else float("nan")
    return out
