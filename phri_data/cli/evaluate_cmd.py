"""`phri evaluate`: score learners on a recorded dataset (replay or closed-loop)."""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

import typer

from phri_data.errors import ConfigError
from phri_data.executors import MAX_JOBS

HELP = """Score learners on every session of a dataset (docs/metrics.md): metrics, statistics, a Markdown report and plots.

--mode replay feeds each session's logged interaction samples to each learner and scores what it learned (final regret, θ error, weight path, undo count); --mode closed-loop re-simulates each session's participant against each learner and scores every metric (effort, interaction time, regret, ...). Paired tests are against `none` when it is listed.

Writes DIR/metrics.parquet, thetas.parquet, summary.parquet, report.md, plots/*.png and evaluation.json; never modifies the dataset.

Example:

  phri record --task cup --learner none --sessions 10 --out runs/cup

  phri evaluate runs/cup --learners map,none --mode closed-loop --out runs/cup-eval --jobs 2

  RAY_ADDRESS=10.0.0.5:6379 phri evaluate /shared/cup --mode closed-loop --executor ray --out /shared/cup-eval

  phri import iact-corl2017 ../shared/datasets/iact_corl2017 --out runs/corl2017

  phri evaluate runs/corl2017 --learners map --mode replay --out runs/corl2017-eval

Replaying imported study sessions (default --profile: their study's) also compares the replayed weights with the study robot's, session by session (study_sessions.parquet, plots/study_final.png).

Closed loop on real sessions, with a twin per participant:

  phri calibrate runs/corl2017 --per-participant --tasks cup,table,laptop --jobs 2 --out runs/twins

  phri evaluate runs/corl2017 --learners map,none --mode closed-loop --twins runs/twins/twins.json --out runs/corl2017-twins
"""  # noqa: E501


COMBINING_LEARNERS = ("gp-q", "hierarchical")


def parse_learner_params(
    pairs: list[str], combine: str, names: tuple[str, ...]
) -> dict[str, dict[str, str]]:
    """``["map.mu=0.004"]`` -> ``{"map": {"mu": "0.004"}}``; ``--combine`` goes to the selected
    gp-q / hierarchical learners."""
    out: dict[str, dict[str, str]] = {}
    for pair in pairs:
        key, sep, value = pair.partition("=")
        learner, dot, setting = key.partition(".")
        if not sep or not dot or not learner or not setting or not value:
            raise ConfigError(f"--learner-param {pair!r}: expected LEARNER.KEY=VALUE")
        out.setdefault(learner, {})[setting] = value
    if combine:
        targets = [n for n in names if n in COMBINING_LEARNERS]
        if not targets:
            raise ConfigError(f"--combine {combine!r}: needs gp-q or hierarchical in --learners")
        for name in targets:
            out.setdefault(name, {})["combine"] = combine
    return out


def evaluate(
    dataset: Path = typer.Argument(..., help="Dataset directory (has dataset.json)."),
    learners: str = typer.Option("map,none", help="Comma-separated learners (phri list learners)."),
    mode: str = typer.Option("replay", help="replay or closed-loop."),
    out: Path = typer.Option(..., help="Output directory (must be empty or new)."),
    jobs: int = typer.Option(
        1, help=f"Session × learner jobs run in parallel (process pool), 1 ≤ J ≤ {MAX_JOBS}."
    ),
    executor: str = typer.Option(
        "process", help="process (local pool of --jobs) or ray (RAY_ADDRESS, else a local Ray)."
    ),
    skip_invalid: bool = typer.Option(
        False, help="Report and skip invalid sessions (e.g. NaN forces) instead of stopping."
    ),
    learner_param: list[str] = typer.Option(
        [],
        help="Learner setting LEARNER.KEY=VALUE (repeatable), finite and within its range, "
        "e.g. map.mu=0.004 (0 < mu ≤ 0.1 rad/(N·m)); the error names the range.",
    ),
    combine: str = typer.Option(
        "",
        help="For gp-q and hierarchical: reward-shaping, q-augmentation, action-biasing or "
        "control-sharing (Knox & Stone).",
    ),
    profile: str = typer.Option(
        "",
        help="Learner profile of the replay: dense (every waypoint free, replanned from the "
        "measured state), corl2017 or hri2018 (the study robots' planner and update rules; "
        "hri2018 replays an imported session's logged plans). Default: an imported "
        "session's study profile (iact-corl2017: corl2017, iact-hri2018: hri2018), else dense.",
    ),
    twins: Path | None = typer.Option(
        None,
        help="--mode closed-loop on an imported study: re-simulate each real session with its "
        "participant's twin (twins.json of `phri calibrate --per-participant`); the report "
        "puts the real and the twin's outcome of the recorded learner side by side.",
    ),
    overwrite: bool = typer.Option(False, help="Replace a previous evaluation at --out."),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.api import evaluate as run_evaluation
    from phri_data.cli.progress import deferred_progress_bar
    from phri_data.evaluators.evaluate import check_learners

    names = check_learners(learners.split(","))
    params = parse_learner_params(learner_param, combine, names)
    with ExitStack() as stack:
        desc = f"evaluating {','.join(names)} ({mode})"
        callback = deferred_progress_bar(stack, desc, enabled=not quiet)
        result = run_evaluation(
            dataset,
            names,
            out=out,
            mode=mode,
            jobs=jobs,
            executor=executor,
            progress=callback,
            skip_invalid=skip_invalid,
            overwrite=overwrite,
            learner_params=params,
            profile=profile or None,
            twins=twins,
        )
    for sid, reason in sorted(result.skipped.items()):
        typer.echo(f"phri: skipped invalid session {sid}: {' '.join(reason.split())}", err=True)
    n_sessions = len({r["session_id"] for r in result.metrics})
    typer.echo(
        f"evaluated {n_sessions} sessions x {len(names)} learners ({mode}); "
        f"wrote {len(result.files)} files to {result.out_dir}"
    )
    typer.echo(f"report: {result.out_dir / 'report.md'}")
