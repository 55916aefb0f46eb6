"""The per-campaign task a worker process runs: simulate each episode (a lone session is a
campaign of one), write its MCAP + steps table, summarise."""

from __future__ import annotations

import hashlib
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from phri_data.errors import PhriDataError
from phri_data.faults import NO_FAULTS, Faults
from phri_data.recorders.config import SessionConfig
from phri_data.schema.records import StepBlock
from phri_data.store.atomic import atomic_path
from phri_data.store.dataset_tables import correction_rows, plan_rows
from phri_data.store.feedback_tables import feedback_rows
from phri_data.store.tables import parquet_bytes, steps_table

if TYPE_CHECKING:
    import pyarrow as pa

    from phri_data.learners import Learner
    from phri_data.recorders.session import SessionRun


@dataclass(frozen=True)
class SessionOutcome:
    """What the parent needs from a finished session (small, picklable).

    feedback: the session's feedback-table rows per kind (`feedback_rows`); files maps
    dataset-relative POSIX paths to sha256; error is a one-line message for a
    `PhriDataError` raised inside the worker (re-raised by the parent).
    """

    session_id: str
    summary: dict[str, Any] = field(default_factory=dict)
    corrections: list[dict[str, Any]] = field(default_factory=list)
    plans: list[dict[str, Any]] = field(default_factory=list)
    feedback: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    files: dict[str, str] = field(default_factory=dict)
    error: str = ""


def record_campaign(
    configs: list[SessionConfig], dataset_dir: Path, faults: Faults = NO_FAULTS
) -> list[SessionOutcome]:
    """Record the episodes of one campaign in order, the learner carried from each to the next;
    stops at the first episode that fails (its outcome holds the error)."""
    outcomes: list[SessionOutcome] = []
    learner: Learner | None = None
    for config in configs:
        outcome, learner = record_session(config, dataset_dir, faults, learner)
        outcomes.append(outcome)
        if outcome.error:
            break
    return outcomes


def record_session(
    config: SessionConfig,
    dataset_dir: Path,
    faults: Faults = NO_FAULTS,
    learner: Learner | None = None,
) -> tuple[SessionOutcome, Learner | None]:
    """Simulate one session into `dataset_dir`; returns its summary rows and file hashes, and
    its learner (None after an error) for the campaign's next episode. ``faults``: the write
    stages of its MCAP and steps table (`phri_data.faults`); ``learner``: the previous
    episode's."""
    from phri_data.recorders.session import run_session
    from phri_data.recorders.summary import fill_correction_forces, session_summary

    sid = config.session_id
    mcap_rel = f"sessions/{sid}.mcap"
    steps_rel = f"tables/steps/{sid}.parquet"
    try:
        # The steps table is encoded in memory in a thread from the end of the loop on (beside
        # the MCAP's final chunk and fsync), then written and fsynced there once the MCAP is
        # closed (the mcap-closed stage still comes first) while the summary is computed here.
        with ThreadPoolExecutor(1, thread_name_prefix="steps-table") as pool:
            encoded: list[Future[pa.Buffer]] = []

            def encode(run: SessionRun) -> None:
                encoded.append(pool.submit(_steps_parquet, sid, run.steps))

            run = run_session(config, dataset_dir / mcap_rel, faults, learner, encode)
            trace = run.trace
            if trace is None:
                raise PhriDataError(f"session {sid}: the loop produced no trace")
            # one worker: this runs after the encoding, in order
            steps_sha = pool.submit(_write_steps, dataset_dir / steps_rel, encoded[0], faults)
            fill_correction_forces(trace, run.steps)
            summary = session_summary(run.setup, trace, run.steps, run.q_final)
            files = {mcap_rel: run.mcap_sha256, steps_rel: steps_sha.result()}
            feedback = feedback_rows(sid, run.feedback)
    except PhriDataError as err:
        return SessionOutcome(session_id=sid, error=f"session {sid}: {err}"), None
    outcome = SessionOutcome(
        session_id=sid,
        summary=summary,
        corrections=correction_rows(sid, trace.corrections),
        plans=plan_rows(sid, trace.plans),
        feedback=feedback,
        files=files,
    )
    return outcome, run.setup.learner


def _steps_parquet(session_id: str, steps: list[StepBlock]) -> pa.Buffer:
    """The session's steps table encoded as its Parquet file (`parquet_bytes`), in memory."""
    return parquet_bytes(steps_table(session_id, steps))


def _write_steps(path: Path, encoded: Future[pa.Buffer], faults: Faults) -> str:
    """Write the encoded steps table atomically (`write_parquet_sha256`'s stages); its sha256."""
    data = encoded.result()
    with atomic_path(path, make_parents=True, faults=faults) as tmp, tmp.open("wb") as f:
        f.write(data)
    return hashlib.sha256(data).hexdigest()
