"""`phri demo`: record the study tasks with and without learning, summarise, import the real
CoRL 2017 logs when they are at hand, and (unless ``--no-check``) run the CoRL 2017 scientific
check in closed loop."""

from __future__ import annotations

import shutil
from pathlib import Path

import typer

from phri_data.errors import ConfigError
from phri_data.executors import MAX_JOBS
from phri_data.recorders.limits import MAX_SESSIONS

HELP = """Record a demo dataset, summarise it, and run the CoRL 2017 scientific check.

Records cup, table and laptop sessions with none and map, prints effort per task and learner,
and reproduces the direction of the CoRL 2017 results (map vs none, closed loop, 10 simulated
participants per task, paired; effect sizes with 95 % CIs).

When the CoRL 2017 study logs are present (--study-logs PATH, else $PHRI_SHARED_DATASETS/iact_corl2017 or ../shared/datasets/iact_corl2017), imports its cup, table and laptop sessions into DIR/study-logs and prints effort, interaction time and cost per task for methods A and B; otherwise says so and skips.

Writes DIR/dataset (open a session with `rerun DIR/dataset/sessions/<id>.mcap`), DIR/study-logs and DIR/scientific-check (dataset, evaluation with report.md and plots, scientific_check.md).

Example:

  phri demo --out phri-demo

  phri demo --out phri-demo --study-logs ~/iact_control/src/data/experimental
"""  # noqa: E501

DEMO_TASKS = ("cup", "table", "laptop")
DEMO_LEARNERS = ("none", "map")
DEMO_PARTS = ("dataset", "study-logs", "scientific-check")


def prepare_demo_dir(out: Path) -> None:
    """Create `out`, or clear a previous demo there (only ever the demo's own parts)."""
    if out.exists() and not out.is_dir():
        raise ConfigError(f"--out {out}: exists and is not a directory")
    if out.is_dir():
        foreign = sorted(p.name for p in out.iterdir() if p.name not in DEMO_PARTS)
        if foreign:
            raise ConfigError(
                f"--out {out}: not a phri demo folder (holds {', '.join(foreign[:3])}); "
                "choose a new or empty folder"
            )
        for part in DEMO_PARTS:
            if (out / part).is_dir():
                shutil.rmtree(out / part)
    out.mkdir(parents=True, exist_ok=True)


def demo(
    out: Path = typer.Option(Path("phri-demo"), help="Output folder."),
    sessions: int = typer.Option(
        2, help=f"Sessions per task and learner in the demo dataset, 1 ≤ N ≤ {MAX_SESSIONS:,}."
    ),
    seed: int = typer.Option(0, help="Base seed, 0 ≤ S ≤ 2**63 - 1."),
    jobs: int = typer.Option(2, help=f"Parallel sessions, 1 ≤ J ≤ {MAX_JOBS}."),
    check: bool = typer.Option(True, help="Run the CoRL 2017 scientific check (~2 min)."),
    study_logs: Path | None = typer.Option(
        None, help="The CoRL 2017 log folder (default: ../shared/datasets/iact_corl2017)."
    ),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.cli.progress import progress_bar
    from phri_data.datasets.query import summarize_effort
    from phri_data.evaluators.scientific_check import HUMAN, run_scientific_check
    from phri_data.executors import make_executor
    from phri_data.recorders.config import RecordConfig
    from phri_data.recorders.record import record_dataset

    configs = [  # checks --sessions and --seed before anything is written
        RecordConfig(task=t, learner=lrn, human=HUMAN, sessions=sessions, seed=seed)
        for t in DEMO_TASKS
        for lrn in DEMO_LEARNERS
    ]
    make_executor("process", jobs)  # checks --jobs
    prepare_demo_dir(out)
    dataset = out / "dataset"
    typer.echo(
        f"phri demo: simulated sessions (MuJoCo JACO2 twin, the {HUMAN} human fitted to the "
        "study's participants, the study robot's planner)"
    )
    with progress_bar("recording demo", enabled=not quiet) as callback:
        result = record_dataset(configs, dataset, jobs=jobs, name="phri-demo", progress=callback)
    typer.echo(summarize_effort(dataset))
    typer.echo(f"wrote {len(result.session_ids)} sessions to {dataset}")
    first = dataset / "sessions" / (result.session_ids[0] + ".mcap")
    typer.echo(f"open one in Rerun:  rerun {first}")
    typer.echo(
        f"query with DuckDB:  duckdb -c \"SELECT * FROM '{dataset}/tables/sessions.parquet'\""
    )
    _study_logs_section(out / "study-logs", study_logs, quiet)
    if not check:
        return
    typer.echo("")
    with progress_bar("scientific check", enabled=not quiet) as callback:
        outcome = run_scientific_check(out / "scientific-check", jobs=jobs, progress=callback)
    typer.echo(outcome.text())
    typer.echo(f"wrote the check to {out / 'scientific-check'}")


def _study_logs_section(out: Path, folder: Path | None, quiet: bool) -> None:
    """Import the CoRL 2017 cup/table/laptop logs (+ references) and print their table."""
    from phri_data.cli.progress import progress_bar
    from phri_data.importers import IMPORTERS
    from phri_data.importers.run import import_study
    from phri_data.importers.summary import CORL_TASKS, corl_table, default_corl_folder

    source = folder if folder is not None else default_corl_folder()
    typer.echo("")
    if not (source / "force").is_dir():
        typer.echo(f"real study logs: none at {source} (give --study-logs PATH); skipped")
        return
    importer = IMPORTERS.get("iact-corl2017")()
    typer.echo(f"real study logs: {importer.citation}")
    only = [f"corl2017-p*-{t}-*" for t in CORL_TASKS] + ["corl2017-optimal-*"]
    with progress_bar("importing CoRL 2017 logs", enabled=not quiet) as callback:
        result = import_study(importer, source, out, only=only, name="corl2017", progress=callback)
    typer.echo(corl_table(out))
    typer.echo(f"imported {len(result.session_ids)} sessions from {source} to {out}")
