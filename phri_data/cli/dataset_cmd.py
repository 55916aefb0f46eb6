"""`phri dataset info|verify|repair|sql|merge|split`: inspect, check, fix and reshape datasets."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import typer

from phri_data.errors import ConfigError

HELP = """Inspect, verify, repair, query, merge and split datasets.

Example:

  phri dataset info runs/cup-map

  phri dataset verify runs/cup-map
"""

INFO_HELP = """Sessions, tasks, learners, human models, duration, size and format version.

Reads the manifest and tables/sessions.parquet only (no MCAP or other session file is opened).

Example:

  phri dataset info runs/cup-map
"""

VERIFY_HELP = """Check every checksum, every MCAP (summary, chunk CRCs, topics and types) and every table.

Prints one line per problem, naming its file; exits 1 when there are problems, 0 when the dataset is clean. Never writes.

Example:

  phri dataset verify runs/cup-map
"""  # noqa: E501

REPAIR_HELP = """Fix what can be fixed: rebuild damaged MCAPs, regenerate missing or stale tables from the MCAPs, rewrite the manifest (a format 1.x dataset is migrated to 2.0.0).

Never deletes a file: everything replaced is kept in DIR/.repair-backup/<n>/. Verifies the result afterwards (exit 1 if problems remain).

Example:

  phri dataset repair runs/cup-map
"""  # noqa: E501

SQL_HELP = """Run one read-only SELECT with DuckDB over the dataset's tables.

Views: sessions, steps, corrections, plans (tables/*.parquet), files (the file table); a query gets the views it names. Only a single SELECT statement is accepted; files outside the dataset cannot be read and nothing can be written.

Example:

  phri dataset sql runs/cup-map "SELECT learner, task, avg(effort_l2_Nm) FROM sessions GROUP BY ALL"

  phri dataset sql runs/cup-map "SELECT * FROM corrections" --csv > corrections.csv
"""  # noqa: E501

MERGE_HELP = """Merge datasets into a new one (inputs are never changed).

Session ids must be unique: an id in several inputs is refused unless the session is byte-identical in all of them (then it is kept once). Every copied file is checked against its checksum.

Example:

  phri dataset merge runs/cup-none runs/cup-map --out runs/cup
"""  # noqa: E501

SPLIT_HELP = """Split a dataset into one dataset per task, learner or participant (OUTDIR/<value>/).

Example:

  phri dataset split runs/cup --by learner --out runs/cup-by-learner
"""

MAX_TABLE_ROWS = 1_000_000
"""Most rows `sql` prints as an aligned table (its text is built in memory; --csv writes all)."""

app = typer.Typer(
    help=HELP,
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.command("info", help=INFO_HELP)
def info(dataset: Path = typer.Argument(..., help="Dataset directory.")) -> None:
    from phri_data.datasets.info import dataset_info, info_lines

    for line in info_lines(dataset_info(dataset)):
        typer.echo(line)


@app.command("verify", help=VERIFY_HELP)
def verify(
    dataset: Path = typer.Argument(..., help="Dataset directory."),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.cli.progress import progress_bar
    from phri_data.datasets.integrity.verify import verify_dataset

    with progress_bar(f"verifying {dataset}", enabled=not quiet) as callback:
        report = verify_dataset(dataset, progress=callback)
    for note in report.notes:
        typer.echo(f"note: {note}")
    for problem in report.problems:
        typer.echo(str(problem))
    size = f"{report.files} files, {report.bytes / 1e6:.1f} MB"
    if report.problems:
        n = len(report.problems)
        typer.echo(f"{dataset}: {n} problem{'' if n == 1 else 's'} ({size} checked)")
        raise typer.Exit(1)
    typer.echo(f"{dataset}: ok ({size} checked)")


@app.command("repair", help=REPAIR_HELP)
def repair(
    dataset: Path = typer.Argument(..., help="Dataset directory."),
    verify_after: bool = typer.Option(True, "--verify/--no-verify", help="Verify afterwards."),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.cli.progress import progress_bar
    from phri_data.datasets.integrity.repair import repair_dataset

    with progress_bar(f"repairing {dataset}", enabled=not quiet) as callback:
        report = repair_dataset(dataset, progress=callback)
    for rel, what in report.actions:
        typer.echo(f"{rel}: {what}")
    for problem in report.unfixed:
        typer.echo(f"cannot fix: {problem}")
    if report.backup is not None:
        typer.echo(f"replaced files are kept in {report.backup}")
    if not report.actions:
        typer.echo(f"{dataset}: nothing to repair")
    if verify_after:
        verify(dataset, quiet=quiet)
    elif report.unfixed:
        raise typer.Exit(1)


@app.command("sql", help=SQL_HELP)
def sql(
    dataset: Path = typer.Argument(..., help="Dataset directory."),
    query: str = typer.Argument(..., help="One SELECT statement over the views."),
    as_csv: bool = typer.Option(False, "--csv", help="Print CSV instead of a table."),
    parquet: Path | None = typer.Option(None, "--parquet", help="Write the result to this file."),
    limit: int = typer.Option(
        100,
        help=f"Rows shown in the table, 1 ≤ N ≤ {MAX_TABLE_ROWS:,} (all rows in --csv/--parquet).",
    ),
    overwrite: bool = typer.Option(False, help="Replace an existing --parquet file."),
) -> None:
    from phri_data.datasets.sql import csv_rows, format_table, run_query

    if as_csv and parquet is not None:
        raise ConfigError("--csv and --parquet exclude each other")
    if not 1 <= limit <= MAX_TABLE_ROWS:
        raise ConfigError(f"--limit must be between 1 and {MAX_TABLE_ROWS}, got {limit}")
    if parquet is not None:
        _check_parquet_out(parquet, dataset, overwrite)
    table = run_query(dataset, query)
    if parquet is not None:
        from phri_data.store.tables import write_parquet

        write_parquet(parquet, table)
        typer.echo(f"wrote {table.num_rows} rows to {parquet}")
    elif as_csv:
        writer = csv.writer(sys.stdout, lineterminator="\n")
        for row in csv_rows(table):
            writer.writerow(row)
    else:
        typer.echo(format_table(table, limit))


@app.command("merge", help=MERGE_HELP)
def merge(
    datasets: list[Path] = typer.Argument(..., help="Two or more dataset directories."),
    out: Path = typer.Option(..., help="New dataset directory (must not exist or be empty)."),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.cli.progress import progress_bar
    from phri_data.datasets.merge import merge_datasets

    with progress_bar(f"merging into {out}", enabled=not quiet) as callback:
        result = merge_datasets(datasets, out, progress=callback)
    for note in result.notes:
        typer.echo(f"note: {note} (kept once)")
    if result.warning:
        typer.echo(f"warning: {result.warning}", err=True)
    typer.echo(f"wrote {result.sessions} sessions to {result.path}")


@app.command("split", help=SPLIT_HELP)
def split(
    dataset: Path = typer.Argument(..., help="Dataset directory."),
    by: str = typer.Option(..., help="task, learner or participant."),
    out: Path = typer.Option(..., help="New directory for the parts (must not exist or be empty)."),
    quiet: bool = typer.Option(False, help="No progress bar."),
) -> None:
    from phri_data.cli.progress import progress_bar
    from phri_data.datasets.merge import split_dataset

    with progress_bar(f"splitting {dataset} by {by}", enabled=not quiet) as callback:
        results = split_dataset(dataset, by, out, progress=callback)
    for r in results:
        typer.echo(f"wrote {r.sessions} sessions to {r.path}")


def _check_parquet_out(path: Path, dataset: Path, overwrite: bool) -> None:
    if path.resolve().is_relative_to(dataset.resolve()):
        raise ConfigError(f"--parquet {path}: inside the dataset; write results elsewhere")
    if path.exists() and not overwrite:
        raise ConfigError(f"--parquet {path}: exists (use --overwrite)")
    if path.is_dir():
        raise ConfigError(f"--parquet {path}: is a directory")
