"""`phri calibrate`: fit a simulated human to the real sessions of an imported study."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import typer

from phri_data.errors import ConfigError
from phri_data.executors import MAX_JOBS

if TYPE_CHECKING:
    from phri_data.calibration.fit import CalibrationRequest


HELP = """Fit a simulated human's parameters to the real participants of an imported study.

Simulates --participants sessions per task with learner none under the study robot's profile for each candidate parameter set, compares them with the real sessions of --condition (effort, interaction time, number, length and timing of corrections, peak torque per joint, path length and deviation), and lets CMA-ES minimise the distance. Writes OUT/human_params.json (use it with `phri record --human-params FILE`), OUT/report.md, OUT/plots/calibration.png, OUT/behaviour.parquet and OUT/journal.jsonl (every evaluation: run the same command again to resume a killed calibration).

Example:

  phri import iact-corl2017 ../shared/datasets/iact_corl2017 --out runs/corl2017

  phri calibrate runs/corl2017 --condition A --tasks cup,table,laptop --jobs 2 --out runs/cal

  phri record --task cup --learner map --human-params runs/cal/human_params.json --out runs/cup

  phri calibrate runs/corl2017 --per-participant --start runs/cal/human_params.json --participants 4 --budget 88 --jobs 2 --out runs/twins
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
        "", help="Comma-separated parameters to fit (default: all 15 of the fit ranges)."
    ),
    participants: int = typer.Option(
        10,
        help="Simulated participants per task, 1 ≤ P ≤ 1000 (per twin: its sessions per task; "
        "4 is plenty).",
    ),
    budget: int = typer.Option(
        330,
        help="Candidate evaluations (whole CMA-ES generations, at least two), ≤ 100,000; per "
        "twin with --per-participant (88 is plenty from a --start).",
    ),
    per_participant: bool = typer.Option(
        False,
        help="Fit one twin per study participant on that participant's sessions: "
        "OUT/twins/<participant>.json and OUT/twins.json, for `phri evaluate --mode "
        "closed-loop --twins OUT/twins.json`.",
    ),
    start: Path | None = typer.Option(
        None,
        help="Start from this human-parameter file (e.g. an earlier fit) with half the step; "
        "with --per-participant, every twin.",
    ),
    popsize: int = typer.Option(
        0, help="Candidates per generation, 2 ≤ N ≤ 1000 (0: CMA-ES's default, 11)."
    ),
    seed: int = typer.Option(
        0, help="Seed of the simulated participants and of CMA-ES, 0 ≤ S ≤ 2**31 - 2."
    ),
    profile: str = typer.Option(
        "", help="Learner profile of the simulated robot (default: the study's own)."
    ),
    jobs: int = typer.Option(1, help=f"Sessions simulated in parallel, 1 ≤ J ≤ {MAX_JOBS}."),
    executor: str = typer.Option(
        "process", help="process (local pool of --jobs) or ray (RAY_ADDRESS, else a local Ray)."
    ),
    human_params: Path | None = typer.Option(
        None,
        help="Do not fit: check this human-parameter file against every condition of DATASET "
        "(e.g. a CoRL 2017 fit on the HRI 2018 import) and write OUT/report.md.",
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

    _check_out(out, JOURNAL_NAME, allow_report=human_params is not None)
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
    if human_params is not None:
        _check_file(request, human_params, human, quiet)
        return
    begin = None if start is None else _start_values(start)
    if per_participant:
        _fit_twins(request, begin, quiet)
        return
    with progress_bar(f"calibrating {human}", enabled=not quiet) as callback:
        result = run_fit(request, progress=callback, start=begin)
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


def _start_values(path: Path) -> dict[str, float]:
    """Every numeric parameter of the human of a human-parameter file."""
    from phri_data.humans import HUMANS
    from phri_data.humans.params_file import read_human_params

    doc = read_human_params(path)
    params = HUMANS.get(doc.model)(**doc.params).params.to_dict()
    return {k: float(v) for k, v in params.items() if not isinstance(v, str)}


def _fit_twins(request: CalibrationRequest, begin: dict[str, float] | None, quiet: bool) -> None:
    from phri_data.calibration.report import write_twins_report
    from phri_data.calibration.twins import TWINS_INDEX, calibrate_twins
    from phri_data.cli.progress import progress_bar

    with progress_bar("fitting twins", enabled=not quiet) as callback:
        twins = calibrate_twins(request, begin, callback)
    report = write_twins_report(twins, request.out)
    for twin in twins:
        typer.echo(f"{twin.participant}: loss {twin.loss:.3g} -> {twin.file}")
    typer.echo(f"wrote {request.out / TWINS_INDEX} and {report}")


def _check_file(request: CalibrationRequest, path: Path, human: str, quiet: bool) -> None:
    import dataclasses

    from phri_data.calibration.fit import check_human
    from phri_data.calibration.report import write_check
    from phri_data.cli.progress import progress_bar
    from phri_data.humans.params_file import read_human_params

    doc = read_human_params(path)
    if human != "rational" and human != doc.model:
        raise ConfigError(f"--human {human!r} disagrees with --human-params {path} ({doc.model!r})")
    request = dataclasses.replace(request, human=doc.model)
    with progress_bar(f"checking {path.name}", enabled=not quiet) as callback:
        validation = check_human(request, doc.params, progress=callback)
    request.out.mkdir(parents=True, exist_ok=True)
    report = write_check(validation, str(path), request.dataset, request.out)
    for r in validation.ratios:
        typer.echo(
            f"{r.task:<10} {r.metric:<18} {'/'.join(r.conditions)} study {r.real:.3g} "
            f"sim {r.sim:.3g} (p {r.p_value:.2g})"
        )
    for c in validation.realism:
        typer.echo(
            f"{c.task:<10} realism {c.condition}: paths at most {c.sim_path_ratio:.2f}x the plan "
            f"(real {c.real_path_ratio:.2f}x), {c.sim_force_limit_share:.0%} of contact at the "
            f"force limit{'' if c.passed else ' (check failed)'}"
        )
    typer.echo(f"wrote {report}")


def _names(text: str) -> tuple[str, ...] | None:
    names = tuple(n.strip() for n in text.split(",") if n.strip())
    return names or None


def _check_out(out: Path, journal: str, *, allow_report: bool = False) -> None:
    """Refuse a --out that is a file, or a non-empty folder that holds no calibration (or, for
    a check, no earlier check's report)."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a folder")
    ours = (out / journal).is_file() or (allow_report and (out / "report.md").is_file())
    if out.is_dir() and any(out.iterdir()) and not ours:
        raise ConfigError(f"--out {out}: not empty and holds no calibration ({journal})")
