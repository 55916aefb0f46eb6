"""`phri experiment`: regret against the number of feedback events, one curve per condition."""

from __future__ import annotations

from contextlib import ExitStack
from pathlib import Path

import typer

from phri_data.executors import MAX_JOBS
from phri_data.recorders.limits import MAX_DURATION_S, MAX_FEEDBACK_EVENTS, MAX_SESSIONS
from phri_data.recorders.protocol_spec import MAX_QUERIES

HELP = """Learning from every kind of feedback (docs/feedback.md): run every condition closed loop on the same simulated participants (a paired design) and plot regret and θ error against the number of feedback events.

Conditions: corrections only (map, qmdp, rrc); comparisons only (rrc with random and with active, information-gain queries); corrections then comparisons (rrc); corrections with e-stops when the arm enters the task's keep-out zone (rrc). The first, map on corrections, is the paired tests' baseline.

Writes DIR/feedback_curves.parquet, feedback_summary.parquet, report.md, plots/feedback_regret.png (a regret panel per task), plots/feedback_<task>.png and experiment.json.

Example:

  phri experiment --tasks cup,table --participants 10 --queries 8 --seed 0 --jobs 2 --out runs/feedback
"""  # noqa: E501


def experiment(
    out: Path = typer.Option(..., help="Output directory (must be empty or new)."),
    tasks: str = typer.Option("cup", help="Comma-separated objective tasks (phri list tasks)."),
    participants: int = typer.Option(
        10, help=f"Simulated participants per task (paired), 1 ≤ N ≤ {MAX_SESSIONS}."
    ),
    queries: int = typer.Option(
        8, help=f"Comparison queries per session where a protocol asks, 1 ≤ Q ≤ {MAX_QUERIES}."
    ),
    max_events: int = typer.Option(
        10, help=f"The curves' last number of feedback events, 1 ≤ K ≤ {MAX_FEEDBACK_EVENTS}."
    ),
    seed: int = typer.Option(
        0, help="Base seed, 0 ≤ s ≤ 2⁶³−1: participant i of seed s is the same person."
    ),
    duration: float | None = typer.Option(
        None,
        help=f"Session length in s, 0 < T ≤ {MAX_DURATION_S:g} in whole 0.1 s blocks "
        "(default: each task's own, 15 s for the study tasks).",
    ),
    human: str | None = typer.Option(
        None,
        help="Simulated human model (phri list humans); default corl2017, fitted to the "
        "CoRL 2017 participants.",
    ),
    jobs: int = typer.Option(1, help=f"Sessions run in parallel, 1 ≤ J ≤ {MAX_JOBS}."),
    executor: str = typer.Option("process", help="process or ray."),
    overwrite: bool = typer.Option(False, help="Replace a previous experiment at --out."),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.api import feedback_experiment
    from phri_data.cli.progress import deferred_progress_bar

    names = [t.strip() for t in tasks.split(",") if t.strip()]
    with ExitStack() as stack:
        desc = f"feedback experiment ({','.join(names)})"
        callback = deferred_progress_bar(stack, desc, enabled=not quiet)
        result = feedback_experiment(
            out,
            tasks=names,
            participants=participants,
            queries=queries,
            max_events=max_events,
            seed=seed,
            human=human,
            duration_s=duration,
            jobs=jobs,
            executor=executor,
            overwrite=overwrite,
            progress=callback,
        )
    typer.echo(f"wrote {len(result.files)} files to {result.out_dir}")
    typer.echo(f"report: {result.out_dir / 'report.md'}")
