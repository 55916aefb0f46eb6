"""`phri calibrate`: fit a simulated human to the real sessions of an imported study."""

from __future__ import annotations

from pathlib import Path

import typer

from phri_data.datasets.executors import MAX_JOBS
from phri_data.errors import ConfigError

HELP = """Fit a simulated human's parameters to the real participants of an imported study.

Simulates --participants sessions per task with learner none under the study robot's profile for each candidate parameter set, compares them with the real sessions of --condition (effort, interaction time, number, length and timing of corrections, peak torque per joint, path length and deviation), and lets CMA-ES minimise the distance. Writes OUT/human_params.json (use it with `phri record --human-params FILE`), OUT/report.md, OUT/plots/calibration.png, OUT/behaviour.parquet and OUT/journal.jsonl (every evaluation: run the same command again to resume a killed calibration).

Example:

  phri import iact-corl2017 ../shared/datasets/iact_corl2017 --out runs/corl2017

  phri calibrate runs/corl2017 --condition A --tasks cup,table,laptop --jobs 2 --out runs/cal

  phri record --task cup --learner map --human-params runs/cal/human_params.json --out runs/cup
"""  # noqa: E501


def calibrate(
    dataset: Path = typer.Argument(..., help="An imported study dataset (phri import)."),
    out: Path = typer.Option(..., help="Output folder (new, or a calibration's to resume)."),
    human: str = typer.Option("rational", help="Human model to fit (phri list humans)."),
    condition: str = typer.Option(
        "A", help="Study condition whose sessions are fitted (CoRL 2017: A = no learning)."
    ),
    tasks: str = typer.Option(
        "", help="Comma-separated tasks to fit, e.g. cup,table,laptop (default: every task)."
    ),
    fit: str = typer.Option(
        "", help="Comma-separated parameters to fit (default: all 12 of the fit ranges)."
    ),
    participants: int = typer.Option(10, help="Simulated participants per task, 1 ≤ P ≤ 1000."),
    budget: int = typer.Option(
        240, help="Candidate evaluations (whole CMA-ES generations), at least two generations."
    ),
    popsize: int = typer.Option(0, help="Candidates per generation (0: CMA-ES's default)."),
    seed: int = typer.Option(0, help="Seed of the simulated participants and of CMA-ES."),
    profile: str = typer.Option(
        "", help="Learner profile of the simulated robot (default: the study's own)."
    ),
    jobs: int = typer.Option(1, help=f"Sessions simulated in parallel, 1 ≤ J ≤ {MAX_JOBS}."),
    executor: str = typer.Option(
        "process", help="process (local pool of --jobs) or ray (RAY_ADDRESS, else a local Ray)."
    ),
    overwrite: bool = typer.Option(
        False, help="Start afresh: replace the journal at --out (once the inputs are checked)."
    ),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.calibration.fit import CalibrationRequest
    from phri_data.calibration.fit import calibrate as run_fit
    from phri_data.calibration.journal import JOURNAL_NAME
    from phri_data.calibration.report import realism, write_outputs
    from phri_data.cli.progress import progress_bar

    _check_out(out, JOURNAL_NAME)
    request = CalibrationRequest(
        dataset=dataset,
        out=out,
        human=human,
        condition=condition,
        tasks=_names(tasks),
        fit=_names(fit),
        participants=participants,
        budget=budget,
        popsize=popsize,
        seed=seed,
        profile=profile or None,
        jobs=jobs,
        executor=executor,
        overwrite=overwrite,
    )
    with progress_bar(f"calibrating {human}", enabled=not quiet) as callback:
        result = run_fit(request, progress=callback)
    write_outputs(result, out)
    if result.resumed:
        typer.echo(f"resumed: {result.resumed} evaluations were in {out / JOURNAL_NAME}")
    typer.echo(f"loss {result.loss:.4g} after {result.evaluations} evaluations")
    typer.echo("task     metric               real      sim  ratio    KS")
    for d in result.distances:
        if d.metric in ("effort_l2_Nm", "interaction_time_s", "n_corrections", "path_ratio"):
            typer.echo(
                f"{d.task:<8} {d.metric:<18} {d.mean_real:>7.4g} {d.mean_sim:>8.4g} "
                f"{d.ratio:>6.2f} {d.ks:>5.2f}"
            )
    checks = realism(result)
    typer.echo(
        f"realism: at most {checks['at_force_limit_fraction']:.0%} of contact at the force "
        f"limit, paths at most {checks['path_ratio']:.2f}x the plan"
    )
    typer.echo(f"wrote {out / 'human_params.json'} and {out / 'report.md'}")


def _names(text: str) -> tuple[str, ...] | None:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    return names or None


def _check_out(out: Path, journal: str) -> None:
    """Refuse a --out that is a file, or a non-empty folder that holds no calibration."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    if out.is_dir() and any(out.iterdir()) and not (out / journal).is_file():
        raise ConfigError(f"--out {out}: not empty and holds no calibration ({journal})")
