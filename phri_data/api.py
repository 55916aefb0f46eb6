"""The Python API: what `phri record`, `evaluate`, `view` and `dataset sql` run, as functions
for notebooks and scripts (docs/tutorial.md)::

    from phri_data import api

    config = api.record_config("cup", learner="map", sessions=2, duration_s=3.0)
    api.record(config, "runs/cup")
    api.evaluate("runs/cup", "map,none", out="runs/cup-eval")
    sessions = api.dataframe("runs/cup", "sessions")          # pandas; api.table: Arrow
    api.view("runs/cup", session=sessions.session_id[0], save="cup.rrd")

The commands call these same functions (`phri record` builds its config with `record_config`
and records it with `record`, `phri evaluate` runs `evaluate`, `phri dataset sql` runs
`query`; `view` runs `phri_data.viz.view.view`, which `phri view` runs too), so a notebook gets
exactly what the command line gets, and the same one-line `PhriDataError` for a bad input.
Paths may be `str` or `Path`. The heavy modules (MuJoCo, Rerun, the evaluators) are imported
on the first call, not by ``import phri_data.api``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, Final

from phri_data.errors import ConfigError

if TYPE_CHECKING:
    from phri_data.datasets.reader import Dataset
    from phri_data.evaluators.evaluate import EvaluationResult
    from phri_data.evaluators.feedback_experiment import ExperimentResult
    from phri_data.recorders.config import RecordConfig
    from phri_data.recorders.record import RecordResult
    from phri_data.viz.campaign import CampaignResult
    from phri_data.viz.recording import RrdResult

PathLike = str | os.PathLike[str]
ProgressCallback = Callable[[int, int], None]
"""``progress(done, total)``: sessions (record) or session × learner jobs (evaluate) done."""

TABLES: Final = ("sessions", "corrections", "plans", "steps")
"""The tables of a dataset (docs/format.md#tables); ``steps`` is every session's 1 kHz table."""

__all__ = [
    "TABLES",
    "dataframe",
    "evaluate",
    "feedback_experiment",
    "open_dataset",
    "query",
    "record",
    "record_config",
    "table",
    "view",
    "view_campaign",
]


def open_dataset(path: PathLike) -> Dataset:
    """The dataset at `path`, checked (`phri_data.datasets.reader.open_dataset`): its manifest,
    its sessions in order (``for entry in ds``: id, sessions.parquet row, steps path), and
    ``ds.steps(session_id)``, the 1 kHz samples of one session (`StepBlock`)."""
    from phri_data.datasets.reader import open_dataset as open_checked

    return open_checked(path)


def query(dataset: PathLike, sql: str) -> Any:
    """The result (a `pyarrow.Table`) of one read-only DuckDB SELECT over the views
    `TABLES` of the dataset folder, as ``phri dataset sql DATASET SQL`` runs it."""
    from phri_data.datasets.sql import run_query

    return run_query(dataset, sql)


def table(dataset: PathLike, name: str) -> Any:
    """Every row of one table of the dataset folder (a `pyarrow.Table`): ``sessions`` (one row
    per session, its metrics), ``corrections``, ``plans`` or ``steps`` (1 kHz samples of every
    session, in the units of their column names)."""
    if name not in TABLES:
        raise ConfigError(f"table {name!r}: choose one of {', '.join(TABLES)}")
    return query(dataset, f'SELECT * FROM "{name}"')


def dataframe(dataset: PathLike, name: str) -> Any:
    """`table` as a `pandas.DataFrame` (list columns hold numpy arrays)."""
    return table(dataset, name).to_pandas()


def record_config(
    task: str,
    *,
    learner: str = "none",
    human: str = "",
    human_params: PathLike | None = None,
    human_overrides: Mapping[str, float] | None = None,
    learner_params: Mapping[str, str] | None = None,
    sessions: int = 1,
    seed: int = 0,
    duration_s: float | None = None,
    vary_participants: bool = True,
    profile: str = "",
    arm: str = "",
    episodes: int = 1,
    protocol: str = "corrections",
    teacher_params: Mapping[str, float] | None = None,
) -> RecordConfig:
    """The checked recording plan of ``phri record`` (the options of the same names).

    human: a registered human ("": rational, or the model of `human_params`); human_params: a
    human-parameter file (``phri calibrate``'s human_params.json) whose model and values are
    used, `human_overrides` (HumanParams field -> value) on top; learner_params: learner
    settings as text, e.g. ``{"mu": "0.004"}``; duration_s: simulated seconds per session in
    whole 0.1 s blocks (None: the task's own); profile / arm: "" for the task's study robot's;
    episodes: K > 1 makes each session a campaign of K episodes with the same participant, the
    learner's learnt state carried from one to the next; protocol: the session protocol
    (``corrections+comparisons:3``, docs/simulation.md#session-protocols) and teacher_params
    its simulated teacher's overrides (`phri_data.humans.teacher.TeacherParams` fields).
    """
    model, overrides = _resolve_human(
        human,
        None if human_params is None else Path(human_params),
        dict(human_overrides or {}),
    )
    from phri_data.recorders.config import RecordConfig

    return RecordConfig(
        task=task,
        learner=learner,
        human=model,
        sessions=sessions,
        seed=seed,
        duration_s=duration_s,
        vary_participants=vary_participants,
        human_overrides=overrides,
        learner_params=dict(learner_params or {}),
        profile=profile,
        arm=arm,
        episodes=episodes,
        protocol=protocol,
        teacher_params=dict(teacher_params or {}),
    )


def record(
    config: RecordConfig | Sequence[RecordConfig],
    out: PathLike,
    *,
    jobs: int = 1,
    executor: str = "process",
    overwrite: bool = False,
    progress: ProgressCallback | None = None,
) -> RecordResult:
    """Simulate every session of `config` (one `record_config` or several) into the new
    dataset folder `out`: sessions/*.mcap, tables/*.parquet, dataset.json. jobs: sessions in
    parallel on `executor` ("process" or "ray"); overwrite: replace a dataset at `out`.
    Returns the folder, the session ids and their sessions.parquet rows."""
    from phri_data.recorders.config import RecordConfig
    from phri_data.recorders.record import record_dataset

    configs = [config] if isinstance(config, RecordConfig) else list(config)
    return record_dataset(
        configs, Path(out), jobs=jobs, executor=executor, overwrite=overwrite, progress=progress
    )


def evaluate(
    dataset: PathLike | Dataset,
    learners: str | Sequence[str] = ("map", "none"),
    *,
    out: PathLike,
    mode: str = "replay",
    jobs: int = 1,
    executor: str = "process",
    skip_invalid: bool = False,
    learner_params: Mapping[str, Mapping[str, str]] | None = None,
    profile: str | None = None,
    twins: PathLike | None = None,
    overwrite: bool = False,
    progress: ProgressCallback | None = None,
) -> EvaluationResult:
    """Score `learners` ("map,none" or a sequence of names) on every session of `dataset` in
    `mode` ("replay" or "closed-loop"), as ``phri evaluate`` (dataset: a folder or an
    `open_dataset`): writes `out`/metrics.parquet,
    thetas.parquet, summary.parquet, report.md, plots/ and evaluation.json, and returns their
    rows (``result.metrics``, ``result.summary``: lists of dicts). learner_params: text
    settings per learner (``{"map": {"mu": "0.004"}}``); profile: the learner profile of the
    replay (None: each session's own); twins: a twins.json for closed loop on real sessions."""
    from phri_data.evaluators.evaluate import evaluate as run_evaluation

    names = learners.split(",") if isinstance(learners, str) else list(learners)
    return run_evaluation(
        Path(dataset) if isinstance(dataset, str | os.PathLike) else dataset,
        names,
        mode,
        Path(out),
        jobs=jobs,
        executor=executor,
        progress=progress,
        skip_invalid=skip_invalid,
        overwrite=overwrite,
        learner_params=learner_params,
        profile=profile,
        twins=None if twins is None else Path(twins),
    )


def feedback_experiment(
    out: PathLike,
    *,
    tasks: Sequence[str] = ("cup",),
    participants: int = 10,
    queries: int = 8,
    max_events: int = 10,
    seed: int = 0,
    human: str | None = None,
    duration_s: float | None = None,
    jobs: int = 1,
    executor: str = "process",
    overwrite: bool = False,
    progress: ProgressCallback | None = None,
) -> ExperimentResult:
    """Regret and θ error against the number of feedback events for every condition of
    `phri_data.evaluators.feedback_experiment` (corrections, comparisons, e-stops; paired
    participants), as ``phri experiment``: writes `out`/feedback_curves.parquet,
    feedback_summary.parquet, report.md, plots/ and experiment.json; ``result.rows`` holds the
    per-participant curves. human: the simulated participants' model (None: the
    experiment's ``corl2017``)."""
    from phri_data.evaluators.feedback_experiment import run_experiment

    return run_experiment(
        Path(out),
        tasks=tasks,
        participants=participants,
        queries=queries,
        max_events=max_events,
        seed=seed,
        human=human,
        duration_s=duration_s,
        jobs=jobs,
        executor=executor,
        overwrite=overwrite,
        progress=progress,
    )


def view(
    path: PathLike,
    *,
    save: PathLike,
    session: str | None = None,
    evaluation: PathLike | None = None,
) -> RrdResult:
    """Write the Rerun recording of one session to `save` (an .rrd; open it with
    ``rerun FILE.rrd``), as ``phri view PATH --save FILE``: path is a session .mcap or a
    dataset folder (then `session` picks the session, optional when it holds one); with
    `evaluation` (a `evaluate` output folder) it adds θ̂(t) of every learner replayed there.
    Returns the .rrd path, the session id, those learners and any damaged-MCAP recovery."""
    from phri_data.viz.view import view as build_view

    result, _ = build_view(
        Path(path), session, None if evaluation is None else Path(evaluation), Path(save)
    )
    return result


def view_campaign(
    path: PathLike, campaign: str, *, save: PathLike, evaluation: PathLike | None = None
) -> CampaignResult:
    """Write the Rerun recording of every episode of `campaign` (a ``campaign_id`` of the
    dataset folder `path`) to `save`, the episodes one after another on one session-time
    axis, as ``phri view PATH --campaign ID --save FILE``."""
    from phri_data.viz.view import view_campaign as build_campaign

    return build_campaign(
        Path(path), campaign, None if evaluation is None else Path(evaluation), Path(save)
    )


def _resolve_human(
    human: str, params_file: Path | None, overrides: dict[str, float]
) -> tuple[str, dict[str, float]]:
    """The human model and its overrides from --human, --human-params and --human-param."""
    if params_file is None:
        return human or "rational", overrides
    from phri_data.humans.params_file import read_human_params

    doc = read_human_params(params_file)
    if human and human != doc.model:
        raise ConfigError(
            f"--human {human!r} disagrees with --human-params {params_file} (model {doc.model!r})"
        )
    return doc.model, {**doc.params, **overrides}
