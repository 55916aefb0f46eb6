"""Regenerate a session's Parquet rows from its decoded MCAP (`phri dataset repair`).

The recorder's own code computes the rows again, from the decoded records instead of the live
simulation: the session's `SessionConfig` (the ``config.json`` attachment) rebuilds its task,
participant and planner (`build_session`, deterministic); the 1 kHz samples give the 10 Hz
interaction samples (`interaction_samples`, the definition the session loop used); replaying
them through a `SessionTrace` with the logged θ̂ history gives the corrections exactly as
recorded; `session_summary` gives the sessions row; the feedback topics give the feedback-table
rows (`decode_feedback`). So the steps table, ``corrections.parquet``, ``plans.parquet`` and
feedback rows come out identical to the recorder's, and so does every sessions column except
four:

``task_cost``, ``efficiency_cost``, ``regret`` and ``episode_return`` score the executed
waypoints, whose last one is the arm's state *after* the final 1 ms physics step; that state is
not in the MCAP. It is extrapolated one step from the last sample (q + q̇·dt), so these four can
differ from the recorder's in the last digits. When an earlier sessions row of the session holds
finite values for them, `session_rows` keeps those (``old_row``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Final

import numpy as np
import pyarrow as pa

from phri_data.errors import DatasetError, PhriDataError
from phri_data.store.mcapfile.decode import DecodedSession

FINAL_STATE_COLUMNS: Final = ("task_cost", "efficiency_cost", "regret", "episode_return")
"""sessions.parquet columns that depend on the unrecorded final state (see module docstring)."""


@dataclass(frozen=True)
class SessionRows:
    """The regenerated rows of one session for each dataset table."""

    session: dict[str, Any]
    corrections: list[dict[str, Any]]
    plans: list[dict[str, Any]]
    feedback: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    """Feedback-table rows per kind (`phri_data.store.feedback_tables`), from the feedback
    topics (the MCAP is their source of truth)."""


def steps_table_of(decoded: DecodedSession) -> pa.Table:
    """``tables/steps/<id>.parquet`` content of the session (one row per 1 kHz sample)."""
    from phri_data.store.tables import steps_table

    try:
        return steps_table(decoded.session_id, [decoded.steps])
    except PhriDataError as err:
        raise DatasetError(f"{decoded.path}: cannot rebuild the steps table: {err}") from err


def session_rows(decoded: DecodedSession, old_row: Mapping[str, Any] | None = None) -> SessionRows:
    """The sessions, corrections and plans rows of a complete decoded session."""
    from phri_data.learners.observations import interaction_samples
    from phri_data.recorders.config import session_config_from_dict
    from phri_data.recorders.setup import build_session
    from phri_data.recorders.sink import NullSink
    from phri_data.recorders.summary import (
        SessionTrace,
        fill_correction_forces,
        session_summary,
    )
    from phri_data.robot.world import PHYSICS_DT_S
    from phri_data.store.dataset_tables import correction_rows, plan_rows
    from phri_data.store.feedback_tables import feedback_rows

    where = str(decoded.path)
    if not decoded.complete:
        raise DatasetError(f"{where}: incomplete session (no session_end event)")
    try:
        config = session_config_from_dict(decoded.config)
        setup = build_session(config)
    except PhriDataError as err:
        raise DatasetError(f"{where}: config.json cannot rebuild the session: {err}") from err
    sid = decoded.session_id
    if config.session_id != sid:
        raise DatasetError(f"{where}: config.json is of session {config.session_id!r}, not {sid!r}")
    steps = decoded.steps
    block = round(config.block_s / PHYSICS_DT_S)
    try:
        samples = interaction_samples(steps, block)
    except PhriDataError as err:
        raise DatasetError(f"{where}: {err}") from err
    trace = SessionTrace.empty(setup)
    sink, thetas, k = NullSink(), decoded.thetas, 0

    def take_thetas(t_ns: int, inclusive: bool) -> None:
        nonlocal k
        while k < len(thetas) and (thetas[k].t_ns < t_ns or (inclusive and thetas[k].t_ns == t_ns)):
            trace.theta_t_ns.append(thetas[k].t_ns)
            trace.theta.append(np.asarray(thetas[k].theta, dtype=np.float64))
            k += 1

    for obs in samples:  # the order of SessionLoop._interaction_sample
        t_ns = round(obs.t_s * 1e9)
        take_thetas(t_ns, inclusive=False)
        trace.record_sample(sink, obs, t_ns, trace.theta[-1] if trace.theta else None)
        take_thetas(t_ns, inclusive=True)
    take_thetas(2**63 - 1, inclusive=True)
    if not trace.theta:
        raise DatasetError(f"{where}: no /learner/theta message")
    trace.plans = list(decoded.plans)
    q_final = steps.q_rad[-1] + PHYSICS_DT_S * steps.qd_rad_s[-1]
    trace.finish(sink, q_final, int(steps.t_ns[-1]) + round(PHYSICS_DT_S * 1e9))
    fill_correction_forces(trace, [steps])
    try:
        row = session_summary(setup, trace, [steps], q_final)
    except PhriDataError as err:
        raise DatasetError(f"{where}: cannot recompute the session summary: {err}") from err
    logged = decoded.metadata.get("human_params")
    if logged:
        row["human_params_json"] = logged
    if old_row is not None:
        for col in FINAL_STATE_COLUMNS:
            value = old_row.get(col)
            if isinstance(value, float) and math.isfinite(value):
                row[col] = value
    return SessionRows(
        session=row,
        corrections=correction_rows(sid, trace.corrections),
        plans=plan_rows(sid, trace.plans),
        feedback=feedback_rows(sid, decoded.feedback),
    )
