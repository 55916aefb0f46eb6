"""The evaluation output folder: checks before a run, atomic writes after it.

Layout of ``--out DIR``::

    metrics.parquet      one row per session × learner (`METRICS_SCHEMA`)
    thetas.parquet       θ̂(t) per session × learner (`THETAS_SCHEMA`)
    summary.parquet      statistics per mode × task × learner × metric (`SUMMARY_SCHEMA`)
    report.md            the same as Markdown, with the plots
    plots/*.png          effort, interaction time, regret; θ̂(t) per task
    evaluation.json      what was evaluated (dataset with its provenance, mode, learners,
                         skipped sessions), the package versions that computed the numbers
                         (``provenance``) and the sha256 of every file above; written last,
                         so it marks a complete run

`check_out_dir` runs before any work: the folder must be new or empty (with ``overwrite``: a
previous evaluation, i.e. it has evaluation.json), and it may neither lie inside the dataset nor
contain it, so an evaluation can never touch its input. `write_outputs` runs after all results
are in memory: a failed run writes nothing.
"""

from __future__ import annotations

import json
import shutil
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Final

from phri_data import __version__
from phri_data.errors import EvaluationError
from phri_data.provenance import FIELD as PROVENANCE
from phri_data.provenance import current_provenance
from phri_data.store.atomic import atomic_write_bytes
from phri_data.store.manifest import sha256_file
from phri_data.store.tables import write_rows_table

MARKER: Final = "evaluation.json"
METRICS_FILE: Final = "metrics.parquet"
THETAS_FILE: Final = "thetas.parquet"
SUMMARY_FILE: Final = "summary.parquet"
REPORT_FILE: Final = "report.md"
CURVES_FILE: Final = "curves.parquet"
PLOTS_DIR: Final = "plots"
OUTPUTS: Final = (
    METRICS_FILE,
    THETAS_FILE,
    SUMMARY_FILE,
    REPORT_FILE,
    CURVES_FILE,
    PLOTS_DIR,
    MARKER,
)


def check_out_dir(out_dir: Path, dataset_dir: Path, overwrite: bool) -> None:
    """Raise EvaluationError unless `out_dir` may receive this evaluation (module docstring)."""
    out, data = out_dir.resolve(), dataset_dir.resolve()
    if out == data or data in out.parents:
        raise EvaluationError(f"--out {out_dir}: lies inside the dataset {dataset_dir}")
    if out in data.parents:
        raise EvaluationError(f"--out {out_dir}: contains the dataset {dataset_dir}")
    check_fresh_out_dir(out_dir, overwrite, MARKER, "evaluation")


def check_fresh_out_dir(out_dir: Path, overwrite: bool, marker: str, what: str) -> None:
    """Raise EvaluationError unless `out_dir` is new or empty, or (with ``overwrite``) holds a
    previous `what` (e.g. "evaluation"), marked by its file `marker`."""
    if out_dir.exists() and not out_dir.is_dir():
        raise EvaluationError(f"--out {out_dir}: exists and is not a directory")
    if out_dir.is_dir() and any(out_dir.iterdir()):
        if not overwrite:
            raise EvaluationError(f"--out {out_dir}: directory is not empty (use --overwrite)")
        if not (out_dir / marker).is_file():
            raise EvaluationError(
                f"--out {out_dir}: not a phri-data {what} (no {marker}); refusing to overwrite"
            )


def clear_outputs(out_dir: Path) -> None:
    """Remove the files a previous evaluation wrote (only those, see `OUTPUTS`)."""
    for name in OUTPUTS:
        target = out_dir / name
        if target.is_dir():
            shutil.rmtree(target)
        elif target.exists():
            target.unlink()


def write_table(out_dir: Path, name: str, rows: Sequence[Mapping[str, Any]], schema: Any) -> str:
    """Write one Parquet output atomically; returns its relative name."""
    write_rows_table(out_dir / name, rows, schema)
    return name


def write_text(out_dir: Path, name: str, text: str) -> str:
    """Write one UTF-8 text output atomically; returns its relative name."""
    atomic_write_bytes(out_dir / name, text.encode("utf-8"))
    return name


def write_marker(
    out_dir: Path, facts: Mapping[str, Any], files: Sequence[str], name: str = MARKER
) -> str:
    """Write the marker file `name` (facts, the package versions that computed the numbers,
    `phri_data.provenance`, and the sha256 of `files`) last; returns its name."""
    body = {
        **facts,
        "created_by": f"phri-data {__version__}",
        PROVENANCE: current_provenance(),
        "files": {rel: sha256_file(out_dir / rel) for rel in sorted(files)},
    }
    text = json.dumps(body, sort_keys=True, indent=2, allow_nan=False) + "\n"
    return write_text(out_dir, name, text)
