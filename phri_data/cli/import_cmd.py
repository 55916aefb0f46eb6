"""`phri import`: turn a real study's log folder into a phri-data dataset."""

from __future__ import annotations

from pathlib import Path

import typer

from phri_data.executors import MAX_JOBS

HELP = """Import real study logs (CoRL 2017 / HRI 2018 Jaco studies) as a phri-data dataset.

IMPORTER is iact-corl2017 or iact-hri2018; PATH is the study's folder (src/data/experimental of abajcsy/iact_control, or the copy in ../shared/datasets). Every participant × task × method × attempt becomes sessions/<id>.mcap (the JACO2 twin animated from the logged joint angles: `rerun FILE.mcap`), plus tables/*.parquet (effort, interaction time, task cost, the weights the study robot learned) and dataset.json. The CoRL 2017 optimal demonstrations become reference sessions.

A missing, truncated or non-numeric file, or a file name that does not parse, stops the import before anything is written (file and line in the message, exit status 2); --skip-invalid reports those sessions and imports the rest.

Example:

  phri import iact-corl2017 ../shared/datasets/iact_corl2017 --out runs/corl2017

  phri evaluate runs/corl2017 --learners map,none --mode replay --out runs/corl2017-replay
"""  # noqa: E501


def import_logs(
    importer: str = typer.Argument(..., help="iact-corl2017 or iact-hri2018."),
    path: Path = typer.Argument(..., help="The study's log folder."),
    out: Path = typer.Option(..., help="Output dataset directory (must be empty or new)."),
    skip_invalid: bool = typer.Option(
        False, help="Report and leave out invalid sessions instead of stopping."
    ),
    only: str = typer.Option(
        "",
        help="Import only session ids matching these comma-separated globs, e.g. "
        "'corl2017-p0[01]-*'.",
    ),
    overwrite: bool = typer.Option(False, help="Replace an existing dataset at --out."),
    jobs: int = typer.Option(1, help=f"Sessions written in parallel, 1 ≤ J ≤ {MAX_JOBS}."),
    executor: str = typer.Option(
        "process", help="process (local pool of --jobs) or ray (RAY_ADDRESS, else a local Ray)."
    ),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.cli.progress import progress_bar
    from phri_data.executors import make_executor
    from phri_data.importers import IMPORTERS, REFERENCE
    from phri_data.importers.run import import_study

    factory = IMPORTERS.get(importer)
    make_executor(executor, jobs)  # a bad --executor / --jobs fails before the progress bar
    patterns = [p.strip() for p in only.split(",") if p.strip()]
    with progress_bar(f"importing {importer}", enabled=not quiet) as callback:
        result = import_study(
            factory(),
            path,
            out,
            skip_invalid=skip_invalid,
            overwrite=overwrite,
            only=patterns,
            progress=callback,
            jobs=jobs,
            executor=executor,
        )
    for what, reason in sorted(result.skipped.items()):
        typer.echo(f"phri: skipped invalid {what}: {' '.join(reason.split())}", err=True)
    for rel in result.ignored:
        typer.echo(f"phri: ignored {rel}", err=True)
    n_ref = sum(1 for r in result.rows if r["human"] == REFERENCE)
    typer.echo(
        f"imported {len(result.session_ids)} sessions ({n_ref} reference) from {path} "
        f"to {result.out_dir}"
    )
