"""Import speed: `phri import iact-corl2017` on the whole CoRL 2017 folder vs parsing its CSVs.

In one process (one core, one BLAS thread): first times simply parsing every CSV of the folder
with numpy (each file read and split into float arrays; the floor any importer pays), then the
whole import (`phri_data.importers.run.import_study`: parse and check every file,
the twin's forward kinematics of every sample, MCAP with /tf on every row, Parquet tables,
metrics including the planner runs that final regret and regret need, the manifest), median of
``--repeats``. Prints both times, their ratio (import / parse), sessions per second, and how
much of the import is the planner (the task's θ*-optimal plan and one plan per distinct final
weight). The folder defaults to ``../shared/datasets/iact_corl2017`` next to the repository
(or ``$PHRI_SHARED_DATASETS/iact_corl2017``).

    python benchmarks/import_speed.py [--folder PATH] [--repeats 3]
"""

from __future__ import annotations

import os

# One BLAS thread, as under the `phri` CLI (set before numpy loads; an explicit setting wins).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from phri_data.importers.run import import_study  # noqa: E402
from phri_data.importers.session import TaskModel  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


def default_folder() -> Path:
    shared = os.environ.get("PHRI_SHARED_DATASETS")
    base = Path(shared) if shared else REPO.parent / "shared" / "datasets"
    return base / "iact_corl2017"


def parse_all(folder: Path) -> int:
    """Read every CSV and turn each line's numbers into a float64 array; returns the count."""
    n = 0
    for path in sorted(folder.rglob("*.csv")):
        for line in path.read_text().splitlines():
            cells = line.split(",")
            start = 1 if cells and not _is_number(cells[0]) else 0
            if ":" in cells[0]:
                continue  # the tracked/ header line "total_trajT: <s>"
            n += np.array(cells[start:], dtype=np.float64).size
    return n


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--folder", type=Path, default=default_folder())
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    folder: Path = args.folder
    if not (folder / "force").is_dir():
        print(f"no CoRL 2017 logs at {folder}; give --folder", file=sys.stderr)
        return 2
    n_files = len(list(folder.rglob("*.csv")))
    parse_times, import_times = [], []
    n_values = n_sessions = 0
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(args.repeats):
            t0 = time.perf_counter()
            n_values = parse_all(folder)
            parse_times.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            result = import_study("iact-corl2017", folder, Path(tmp) / f"ds{k}")
            import_times.append(time.perf_counter() - t0)
            n_sessions = len(result.session_ids)
        from phri_data.robot.kinematics import ArmKinematics

        kin = ArmKinematics()
        t0 = time.perf_counter()
        for task in sorted({r["task"] for r in result.rows}):
            model = TaskModel.build(task, kin)
            finals = {tuple(r["theta_final"]) for r in result.rows
                      if r["task"] == task and r["theta_final"] is not None}  # fmt: skip
            for theta in finals:
                model.context.plan(np.asarray(theta), None, 0.0)
        plan_s = time.perf_counter() - t0
    parse_s, import_s = statistics.median(parse_times), statistics.median(import_times)
    print(f"folder: {folder} ({n_files} CSV files, {n_values} numbers, {n_sessions} sessions)")
    print(f"parse every CSV with numpy : {parse_s:8.3f} s")
    print(f"phri import (whole folder) : {import_s:8.3f} s  (median of {args.repeats})")
    print(f"  of which planner runs    : {plan_s:8.3f} s  (θ*-optimal + one per final θ)")
    print(f"ratio import / parse       : {import_s / parse_s:8.1f}")
    print(f"sessions per second        : {n_sessions / import_s:8.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
