"""`evaluate`: score learners on every session of a dataset (docs/metrics.md, `phri evaluate`).

Steps, in this order (nothing is written before step 5, so a failed run writes nothing):

1. validate the arguments: learner names (unknown -> the valid names), mode, jobs, ``out_dir``
   (`phri_data.evaluators.outputs.check_out_dir`);
2. open the dataset (`phri_data.datasets.reader.open_dataset`) and check every session
   (steps table present and finite; closed-loop: a stored config that can be re-simulated).
   An invalid session stops the run, or with ``skip_invalid`` is reported and left out.
   Imported reference sessions (optimal demonstrations, no interaction) are left out and
   counted (`phri_data.evaluators.study_logs`);
3. one job per (session × learner); a learner that does not apply to the session's task kind
   (``learner.applies_to``) gets a ``not-applicable`` row with null metrics instead of a job.
   Imported study sessions replay their logged ~10 Hz rows (``EvalJob.logged``);
4. run the jobs on an executor (`phri_data.executors`: in-process for ``jobs = 1``,
   a spawned local process pool, or Ray); results come back in job order, so every output is
   byte-identical for any ``jobs`` and executor;
5. statistics, then ``metrics.parquet``, ``thetas.parquet``, ``summary.parquet``, PNG plots,
   ``report.md`` and ``evaluation.json`` (`phri_data.evaluators.outputs`), each atomically.

The input dataset is only read, never written.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from phri_data.datasets.reader import Dataset, check_config, open_dataset
from phri_data.errors import DatasetError, EvaluationError, PhriDataError
from phri_data.evaluators import outputs, study_agreement
from phri_data.evaluators.curves import CURVES_SCHEMA, curve_plot, curve_rows, render_curves
from phri_data.evaluators.jobs import MODES, EvalJob, JobOutcome, run_campaign
from phri_data.evaluators.plots import PLOT_METRICS, metric_plot, theta_plot
from phri_data.evaluators.report import ReportInput, render_report
from phri_data.evaluators.statistics import N_RESAMPLES, summary_rows
from phri_data.evaluators.study_logs import (
    citations,
    comparison_rows,
    is_logged,
    is_reference,
)
from phri_data.evaluators.tables import (
    METRICS_SCHEMA,
    STATUS_NOT_APPLICABLE,
    STATUS_OK,
    SUMMARY_SCHEMA,
    THETAS_SCHEMA,
)
from phri_data.evaluators.twins import render_twins, twin_rows
from phri_data.executors import make_executor
from phri_data.metrics import METRIC_COLUMNS
from phri_data.registry import Registry

ProgressCallback = Callable[[int, int], None]
BASELINE = "none"


@dataclass
class EvaluationResult:
    """Where an evaluation went and what it found (the rows of its tables, in memory)."""

    out_dir: Path
    mode: str
    learners: tuple[str, ...]
    metrics: list[dict[str, Any]] = field(default_factory=list)
    summary: list[dict[str, Any]] = field(default_factory=list)
    curves: list[dict[str, Any]] = field(default_factory=list)
    """Learning curves over the episodes of campaigns (`phri_data.evaluators.curves`)."""
    skipped: dict[str, str] = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    references: list[str] = field(default_factory=list)
    jobs: list[EvalJob] = field(default_factory=list)


def evaluate(
    dataset: str | Path | Dataset,
    learners: Sequence[str],
    mode: str,
    out_dir: str | Path,
    *,
    jobs: int = 1,
    executor: str = "process",
    progress: ProgressCallback | None = None,
    skip_invalid: bool = False,
    overwrite: bool = False,
    n_resamples: int = N_RESAMPLES,
    learner_params: Mapping[str, Mapping[str, str]] | None = None,
    profile: str | None = None,
    twins: str | Path | None = None,
) -> EvaluationResult:
    """Evaluate `learners` on every session of `dataset` in `mode`; write into `out_dir`.

    progress(done, total) is called with the number of finished (session × learner) jobs.
    n_resamples: bootstrap resamples per CI; learner_params: text settings per learner name
    (e.g. ``{"gp-q": {"combine": "action-biasing"}}``); profile: the learner profile of every
    replay (`phri_data.learners.profiles`; None: each session's default, its study's profile
    for an imported session, ``dense`` otherwise; closed-loop re-simulates with the recorder's
    ``dense``); twins: a ``twins.json`` whose twins re-simulate the imported sessions of their
    participants in closed loop (`phri_data.evaluators.twins`). See the module docstring for
    the steps.
    """
    names = check_learners(learners)
    params = check_learner_params(names, learner_params or {})
    check_profile(profile, mode)
    if mode not in MODES:
        raise EvaluationError(f"--mode {mode!r}: choose one of {', '.join(MODES)}")
    if jobs < 1:
        raise EvaluationError(f"--jobs must be >= 1, got {jobs}")
    make_executor(executor, jobs)  # unknown executor (or Ray missing): fail before any work
    ds = dataset if isinstance(dataset, Dataset) else open_dataset(dataset)
    if twins is not None:
        from phri_data.evaluators.twins import twin_configs
        from phri_data.humans.params_file import read_twins

        if mode != "closed-loop":
            raise EvaluationError(f"--twins applies to --mode closed-loop only, not {mode!r}")
        ds = ds.with_configs(twin_configs(ds, read_twins(twins)))
    out = Path(out_dir)
    outputs.check_out_dir(out, ds.path, overwrite)
    valid, skipped = check_sessions(ds, mode, skip_invalid)
    plan, rows = plan_jobs(ds, valid, names, mode, params, profile)
    outcomes = run_jobs(plan, jobs, progress, executor)
    by_key = {(o.session_id, o.learner): o for o in outcomes}
    for row in rows:
        outcome = by_key.get((row["session_id"], row["learner"]))
        if outcome is not None:
            row.update(outcome.metrics)
    summary = summary_rows(
        rows,
        METRIC_COLUMNS,
        baseline=BASELINE if BASELINE in names else "",
        n_resamples=n_resamples,
    )
    episodes = {job.session_id: job.episode for job in plan if job.campaign_id}
    result = EvaluationResult(
        out_dir=out,
        mode=mode,
        learners=names,
        metrics=rows,
        summary=summary,
        curves=curve_rows(rows, episodes, mode, names, n_resamples),
        skipped=skipped,
        references=[e.session_id for e in ds if is_reference(e.row)],
        jobs=plan,
    )
    result.files = _write(ds, result, outcomes, overwrite)
    return result


def check_learners(learners: Sequence[str]) -> tuple[str, ...]:
    """Validated learner names, in the given order (unknown -> error listing valid ones)."""
    from phri_data.learners import LEARNERS

    return check_names("--learners", learners, LEARNERS, "learner")


def check_names(
    flag: str, names: Sequence[str], registry: Registry[Any], what: str
) -> tuple[str, ...]:
    """`names` stripped, in order: at least one, each registered, none twice; else a one-line
    EvaluationError naming `flag` and the valid names."""
    chosen = tuple(n.strip() for n in names if n.strip())
    valid = ", ".join(registry.names())
    if not chosen:
        raise EvaluationError(f"{flag}: give at least one; valid: {valid}")
    for name in chosen:
        if name not in registry:
            raise EvaluationError(f"{flag}: unknown {what} {name!r}; valid: {valid}")
    dupes = sorted({n for n in chosen if chosen.count(n) > 1})
    if dupes:
        raise EvaluationError(f"{flag}: {dupes} given more than once")
    return chosen


def check_profile(profile: str | None, mode: str) -> None:
    """A one-line EvaluationError for an unknown profile, or one given in closed-loop mode."""
    from phri_data.learners.profiles import PROFILES

    if profile is None:
        return
    if profile not in PROFILES.names():
        raise EvaluationError(f"--profile {profile!r}: choose one of {', '.join(PROFILES.names())}")
    if mode != "replay":
        raise EvaluationError(f"--profile applies to --mode replay only, not {mode!r}")


def check_learner_params(
    names: Sequence[str], params: Mapping[str, Mapping[str, str]]
) -> dict[str, tuple[tuple[str, str], ...]]:
    """Settings per learner, checked by building each learner once (bad ones: one-line error)."""
    from phri_data.learners.factory import make_learner

    unknown = sorted(set(params) - set(names))
    if unknown:
        raise EvaluationError(f"--learner-param: {unknown} are not among --learners {list(names)}")
    out: dict[str, tuple[tuple[str, str], ...]] = {}
    for name in names:
        given = dict(params.get(name, {}))
        make_learner(name, given)
        out[name] = tuple(sorted(given.items()))
    return out


def check_sessions(ds: Dataset, mode: str, skip_invalid: bool) -> tuple[list[str], dict[str, str]]:
    """(ids of sessions that can be evaluated, {invalid id: reason}); raises on the first
    invalid session unless `skip_invalid`."""
    from phri_data.tasks import TASKS

    valid, skipped = [], {}
    for entry in ds:
        sid = entry.session_id
        if is_reference(entry.row):
            continue  # an optimal demonstration: nothing to replay or re-simulate
        try:
            ds.check_session(sid)
            where = f"{ds.sessions_table}: session {sid!r}"
            try:
                task = TASKS.get(entry.task)
            except PhriDataError as err:
                raise DatasetError(f"{where}: {err}") from err
            theta_star = (entry.row or {}).get("theta_star")
            if theta_star is not None and (
                len(theta_star) != len(task.theta0) or not np.isfinite(theta_star).all()
            ):
                raise DatasetError(
                    f"{where}: field 'theta_star' = {list(theta_star)} is not "
                    f"{len(task.theta0)} finite weights"
                )
            row = entry.row or {}
            if mode == "closed-loop" and is_logged(row) and not row.get("config_json"):
                raise DatasetError(
                    f"{where}: a real session cannot be re-simulated as it was; re-simulate "
                    "it with its participant's twin: --twins TWINS.json (phri calibrate "
                    "--per-participant)"
                )
            if mode == "closed-loop" or (entry.row or {}).get("config_json"):
                config = ds.config(sid)
                check_config(config, str(ds.sessions_table))
                if config.task != entry.task:
                    raise DatasetError(
                        f"{where}: config_json task {config.task!r} != {entry.task!r}"
                    )
        except DatasetError as err:
            if not skip_invalid:
                raise
            skipped[sid] = str(err)
            continue
        valid.append(sid)
    if not valid:
        raise EvaluationError(f"{ds.path}: no valid session to evaluate")
    return valid, skipped


def plan_jobs(
    ds: Dataset,
    session_ids: Sequence[str],
    learners: Sequence[str],
    mode: str,
    learner_params: Mapping[str, tuple[tuple[str, str], ...]] | None = None,
    profile: str | None = None,
) -> tuple[list[EvalJob], list[dict[str, Any]]]:
    """Jobs for applicable (session × learner) pairs and every metrics row (in output order:
    sessions in dataset order, learners in the given order), metrics still null. profile:
    that of every replay (None: `recorded_profile` of the session)."""
    from phri_data.learners import LEARNERS
    from phri_data.tasks import TASKS

    plan, rows = [], []
    feedback = ds.feedback_by_session() if mode == "replay" else {}
    for sid in session_ids:
        entry = ds.session(sid)
        row = entry.row or {}
        task = TASKS.get(entry.task)
        theta_star = row.get("theta_star")
        for name in learners:
            applies = LEARNERS.get(name)().applies_to(task.kind)
            metric_row: dict[str, Any] = {
                "session_id": sid,
                "learner": name,
                "task": entry.task,
                "mode": mode,
                "status": STATUS_OK if applies else STATUS_NOT_APPLICABLE,
                **{m: None for m in METRIC_COLUMNS},
            }
            rows.append(metric_row)
            if applies:
                plan.append(
                    EvalJob(
                        session_id=sid,
                        learner=name,
                        task=entry.task,
                        mode=mode,
                        steps_path=str(entry.steps_path),
                        config_json=row.get("config_json") or None,
                        seed=int(row.get("seed") or 0),
                        index=int(row.get("index") or 0),
                        theta_star=None if theta_star is None else tuple(map(float, theta_star)),
                        learner_params=(learner_params or {}).get(name, ()),
                        logged=is_logged(row),
                        profile=profile or recorded_profile(row),
                        mcap_path=str(ds.path / "sessions" / f"{sid}.mcap"),
                        condition=str(row.get("learner") or ""),
                        campaign_id=str(row.get("campaign_id") or ""),
                        episode=int(row.get("episode") or 0),
                        feedback=tuple(feedback.get(sid, ())),
                    )
                )
    return plan, rows


def recorded_profile(row: Mapping[str, Any]) -> str:
    """The profile a session replays under by default: a simulated session's own (its config's
    ``profile``; absent before format 1.2.0: ``dense``), an imported one's study's."""
    from phri_data.learners.profiles import DEFAULT_PROFILE, default_profile

    text = row.get("config_json")
    if text:
        try:
            value = json.loads(text).get("profile", DEFAULT_PROFILE)
        except (json.JSONDecodeError, AttributeError):
            return DEFAULT_PROFILE  # the job's own config check names the bad field
        return str(value)
    return default_profile(row.get("source"))


def run_jobs(
    plan: Sequence[EvalJob],
    jobs: int,
    progress: ProgressCallback | None = None,
    executor: str = "process",
) -> list[JobOutcome]:
    """Run every job on `executor` with `jobs` at a time; outcomes in `plan` order. The
    episodes of a campaign run as one task, in episode order, with one learner per learner name
    (`run_campaign`).

    A job's PhriDataError becomes an EvaluationError here (remaining jobs are cancelled).
    """
    runner = make_executor(executor, jobs)
    total = len(plan)
    if progress:
        progress(0, total)
    groups = campaign_groups(plan)
    results: list[JobOutcome | None] = [None] * total
    done = 0
    tasks = [tuple(plan[i] for i in group) for group in groups]
    for group, outcomes in zip(groups, runner.map_ordered(run_campaign, tasks), strict=True):
        for i, outcome in zip(group, outcomes, strict=False):
            results[i] = _checked(outcome)
            done += 1
            if progress:
                progress(done, total)
    return [r for r in results if r is not None]


def campaign_groups(plan: Sequence[EvalJob]) -> list[list[int]]:
    """Indices of `plan` grouped into (campaign × learner) tasks in episode order, the groups in
    order of their first job (a lone session's job is a group of one)."""
    groups: dict[tuple[str, str] | int, list[int]] = {}
    for i, job in enumerate(plan):
        key: tuple[str, str] | int = (job.campaign_id, job.learner) if job.campaign_id else i
        groups.setdefault(key, []).append(i)
    return [sorted(g, key=lambda i: plan[i].episode) for g in groups.values()]


def _checked(outcome: JobOutcome) -> JobOutcome:
    if outcome.error:
        raise EvaluationError(outcome.error)
    return outcome


def _write(
    ds: Dataset, result: EvaluationResult, outcomes: Sequence[JobOutcome], overwrite: bool
) -> list[str]:
    """Write every output of `result` (see `phri_data.evaluators.outputs`)."""
    from phri_data.tasks import TASKS

    out = result.out_dir
    if overwrite and out.is_dir():
        outputs.clear_outputs(out)
    out.mkdir(parents=True, exist_ok=True)
    theta_rows = [
        {"session_id": o.session_id, "learner": o.learner, "t_s": t, "theta": th}
        for o in outcomes
        if o.theta is not None
        for t, th in zip(o.t_s, o.theta, strict=True)
    ]
    files = [
        outputs.write_table(out, outputs.METRICS_FILE, result.metrics, METRICS_SCHEMA),
        outputs.write_table(out, outputs.THETAS_FILE, theta_rows, THETAS_SCHEMA),
        outputs.write_table(out, outputs.SUMMARY_FILE, result.summary, SUMMARY_SCHEMA),
    ]
    if result.curves:
        files.append(outputs.write_table(out, outputs.CURVES_FILE, result.curves, CURVES_SCHEMA))
    plots = []
    for metric in PLOT_METRICS[result.mode]:
        rel = f"{outputs.PLOTS_DIR}/{metric}.png"
        if metric_plot(out / rel, metric, result.metrics, result.learners):
            plots.append(rel)
    task_of = {r["session_id"]: r["task"] for r in result.metrics}
    for task in sorted(set(task_of.values())):
        runs: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
        for o in outcomes:
            if o.theta is not None and task_of[o.session_id] == task:
                runs.setdefault(o.learner, []).append((np.asarray(o.t_s), np.asarray(o.theta)))
        spec = TASKS.get(task)
        rel = f"{outputs.PLOTS_DIR}/theta_{task}.png"
        star = np.asarray(spec.theta_star, dtype=np.float64)
        if theta_plot(out / rel, task, tuple(spec.feature_names), star, runs):
            plots.append(rel)
    for task in sorted({str(r["task"]) for r in result.curves}):
        rel = f"{outputs.PLOTS_DIR}/curve_{task}.png"
        if curve_plot(out / rel, task, result.curves):
            plots.append(rel)
    final_thetas = {(o.session_id, o.learner): o.theta[-1] for o in outcomes if o.theta}
    session_rows = {e.session_id: e.row for e in ds if e.row is not None}
    profiles = {j.session_id: j.profile for j in result.jobs}
    study = study_agreement.session_rows(outcomes, session_rows, profiles)
    study_files = study_agreement.write_outputs(out, study)
    files += study_files
    text = render_report(
        ReportInput(
            dataset=str(ds.path),
            dataset_name=ds.manifest.name,
            mode=result.mode,
            learners=result.learners,
            baseline=BASELINE if BASELINE in result.learners else None,
            metric_names=METRIC_COLUMNS,
            metric_rows=result.metrics,
            summary=result.summary,
            skipped=result.skipped,
            plots=plots,
            study_rows=comparison_rows(session_rows, result.metrics, final_thetas),
            study_citations=citations(list(session_rows.values())),
            references=len(result.references),
            study_sessions=study_agreement.render(
                study_agreement.summary_rows(study),
                study_agreement.PLOT_FILE if study_agreement.PLOT_FILE in study_files else None,
            ),
            profiles=sorted(set(profiles.values())) if result.mode == "replay" else (),
            twins=render_twins(twin_rows(session_rows, result.metrics))
            if result.mode == "closed-loop"
            else (),
            curves=render_curves(result.curves, plots),
        )
    )
    files += [*plots, outputs.write_text(out, outputs.REPORT_FILE, text)]
    facts = {
        "dataset": {
            "path": str(ds.path),
            "name": ds.manifest.name,
            "format_version": ds.manifest.format_version,
            "provenance": ds.manifest.provenance,  # null: a dataset of format 1.0
        },
        "mode": result.mode,
        "learners": list(result.learners),
        "sessions": list(dict.fromkeys(r["session_id"] for r in result.metrics)),
        "skipped": dict(sorted(result.skipped.items())),
    }
    if result.mode == "replay":
        facts["profiles"] = dict(sorted(profiles.items()))
    if result.references:
        facts["reference_sessions"] = list(result.references)
    files.append(outputs.write_marker(out, facts, files))
    return files


__all__ = ["EvaluationResult", "check_learners", "evaluate"]
