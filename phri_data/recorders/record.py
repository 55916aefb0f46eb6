"""Record a dataset of simulated sessions (`phri record`), one session per task.

Layout and crash safety (docs/format.md): each session's MCAP is written to
``sessions/<id>.mcap`` and flushed every simulated second; its ``tables/steps/<id>.parquet`` is
written atomically when it completes. The parent process then, in session order, atomically
rewrites ``tables/{sessions,corrections,plans}.parquet`` (and the feedback tables of the kinds
recorded so far) and the manifest, which lists only
completed files (with their sha256). A killed recorder therefore leaves a manifest that names no
partial file, and every flushed second of the interrupted MCAP readable.

Commit cadence: after each of the first `EVERY_SESSION_UNTIL` sessions, then whenever the
sessions completed since the last commit reach 1/`COMMIT_FRACTION` of those committed, and
after the last. Each commit rewrites tables of every session so far, so committing after
every session would cost time quadratic in the run; this cadence keeps the total linear
(about `COMMIT_FRACTION` rewrites of the whole run) while a kill loses from the manifest at
most that fraction of a large run (the lost sessions' complete files stay on disk, unlisted).
The cadence depends only on the session count, so outputs do not depend on timing.

Sessions run on an executor (a local process pool of ``jobs`` by default, or Ray); results
are committed in session order and no output depends on scheduling, so ``--jobs 1``,
``--jobs N`` and ``--executor ray`` give byte-identical datasets.
"""

from __future__ import annotations

import shutil
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Final

from phri_data.errors import ConfigError, RecorderError
from phri_data.executors import make_executor
from phri_data.faults import Faults
from phri_data.provenance import current_provenance
from phri_data.recorders.config import RecordConfig, SessionConfig, campaigns
from phri_data.recorders.outcome import SessionOutcome, record_campaign
from phri_data.store.dataset_tables import write_dataset_tables
from phri_data.store.feedback_tables import FeedbackRows, extend_rows
from phri_data.store.manifest import sha256_file, write_manifest

ProgressCallback = Callable[[int, int], None]

EVERY_SESSION_UNTIL: Final = 64
"""Sessions up to this count are committed one by one."""
COMMIT_FRACTION: Final = 16
"""Beyond them, a commit once the uncommitted sessions reach 1/16 of the committed ones."""


@dataclass
class RecordResult:
    """Where a recording went and what it holds."""

    out_dir: Path
    session_ids: list[str] = field(default_factory=list)
    rows: list[dict[str, Any]] = field(default_factory=list)


def prepare_output_dir(out_dir: Path, overwrite: bool) -> None:
    """Create `out_dir`, refusing a non-empty one unless `overwrite` and it is a dataset.

    With `overwrite`, only a phri-data dataset (it has a dataset.json) is cleared; any other
    non-empty folder is refused so that no unrelated file can be deleted.
    """
    if out_dir.exists() and not out_dir.is_dir():
        raise ConfigError(f"--out {out_dir}: exists and is not a directory")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        if not overwrite:
            raise ConfigError(f"--out {out_dir}: directory is not empty (use --overwrite)")
        if not (out_dir / "dataset.json").is_file():
            raise ConfigError(
                f"--out {out_dir}: not a phri-data dataset (no dataset.json); refusing to overwrite"
            )
        for child in ("sessions", "tables", "dataset.json"):
            target = out_dir / child
            if target.is_dir():
                shutil.rmtree(target)
            elif target.exists():
                target.unlink()
    (out_dir / "sessions").mkdir(parents=True, exist_ok=True)
    (out_dir / "tables" / "steps").mkdir(parents=True, exist_ok=True)


def record_dataset(
    configs: Sequence[RecordConfig],
    out_dir: Path,
    *,
    jobs: int = 1,
    executor: str = "process",
    overwrite: bool = False,
    name: str | None = None,
    progress: ProgressCallback | None = None,
    faults: Faults | None = None,
) -> RecordResult:
    """Record every session of `configs` into the dataset `out_dir`, the sessions running on
    `executor` (`phri_data.executors.EXECUTORS`) with `jobs` at a time.
    ``faults``: crash-test stages (`phri_data.faults`; default: from ``PHRI_FAULT``)."""
    runner = make_executor(executor, jobs)  # unknown name or bad jobs: fail before writing
    faults = Faults.from_env() if faults is None else faults
    sessions = [s for c in configs for s in c.session_configs()]
    ids = [s.session_id for s in sessions]
    if len(set(ids)) != len(ids):
        raise ConfigError("duplicate session ids in the recording plan")
    _validate_names(sessions)
    prepare_output_dir(out_dir, overwrite)
    committer = _Committer(out_dir, name or out_dir.name, [c.__dict__ for c in configs], faults)
    total = len(sessions)
    if progress:
        progress(0, total)
    tasks = [(group, out_dir, faults) for group in campaigns(sessions)]
    done = 0
    for outcomes in runner.map_ordered(record_campaign_task, tasks):
        for outcome in outcomes:
            committer.add(outcome)
            done += 1
            if done == total or _commit_due(done, committer.committed):
                committer.commit()
            if progress:
                progress(done, total)
    return RecordResult(out_dir=out_dir, session_ids=ids, rows=committer.rows)


def _commit_due(done: int, committed: int) -> bool:
    """Whether `done` completed sessions, `committed` of them in the manifest, call for a
    commit (module docstring: commit cadence)."""
    return done <= EVERY_SESSION_UNTIL or (done - committed) * COMMIT_FRACTION >= committed


def record_campaign_task(
    task: tuple[list[SessionConfig], Path, Faults],
) -> list[SessionOutcome]:
    """One executor task: record ``task = (episodes of one campaign, dataset_dir, faults)``."""
    configs, dataset_dir, faults = task
    return record_campaign(configs, dataset_dir, faults)


def _validate_names(sessions: Sequence[SessionConfig]) -> None:
    """Fail before writing anything on an unknown task/learner/human/profile or bad human
    parameter."""
    from phri_data.recorders.setup import build_session

    seen: set[tuple[str, str, str, tuple[tuple[str, float], ...], str]] = set()
    for cfg in sessions:
        key = (cfg.task, cfg.learner, cfg.human, cfg.human_overrides, cfg.profile)
        if key not in seen:
            seen.add(key)
            build_session(cfg)


class _Committer:
    """Appends completed sessions (`add`) to the dataset tables and manifest (`commit`), in
    order."""

    def __init__(
        self, out_dir: Path, name: str, generator: list[dict[str, Any]], faults: Faults
    ) -> None:
        self.out_dir = out_dir
        self.faults = faults
        self.provenance = current_provenance()
        self.name = name
        self.generator = generator
        self.rows: list[dict[str, Any]] = []
        self.corrections: list[dict[str, Any]] = []
        self.plans: list[dict[str, Any]] = []
        self.feedback: FeedbackRows = {}
        self.files: dict[str, str] = {}
        self.committed = 0
        """Sessions the manifest on disk lists."""

    def add(self, outcome: SessionOutcome) -> None:
        if outcome.error:
            if self.committed < len(self.rows):  # keep what completed before the failure
                self.commit()
            raise RecorderError(outcome.error)
        self.rows.append(outcome.summary)
        self.corrections.extend(outcome.corrections)
        self.plans.extend(outcome.plans)
        extend_rows(self.feedback, outcome.feedback)
        self.files.update(outcome.files)

    def commit(self) -> None:
        table_files = write_dataset_tables(
            self.out_dir, self.rows, self.corrections, self.plans, self.faults, self.feedback
        )
        for rel in table_files:
            self.files[rel] = sha256_file(self.out_dir / rel)
        write_manifest(
            self.out_dir,
            name=self.name,
            generator={"record": self.generator},
            sessions=[r["session_id"] for r in self.rows],
            files=self.files,
            provenance=self.provenance,
            faults=self.faults,
        )
        self.committed = len(self.rows)
