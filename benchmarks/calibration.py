"""Calibration speed: wall time of `phri calibrate` and its simulated sessions per second.

Imports the CoRL 2017 cup, table and laptop sessions (from ``--logs``, default
``../shared/datasets/iact_corl2017``), fits the ``rational`` human to condition A with
``--participants`` per task and ``--budget`` evaluations on ``--jobs`` workers (the shipped
``corl2017`` human: 10, 330, 2; target ≤ 30 min on 2 cores), and prints the wall time, the
sessions it simulated and their rate. The baseline, in the same run: the same number of
workers simulating one generation's sessions (`simulate`, no fit, no journal). The last line is
the calibration's sessions per second over the baseline's (1.0 = no overhead).

    python benchmarks/calibration.py [--budget 330] [--participants 10] [--jobs 2]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from phri_data.calibration.fit import CalibrationRequest, Population, calibrate
from phri_data.calibration.sessions import simulate
from phri_data.executors import make_executor
from phri_data.importers.run import import_study

TASKS = ("cup", "table", "laptop")


def main() -> None:
    here = Path(__file__).resolve().parents[1]
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--logs", type=Path, default=here.parent / "shared/datasets/iact_corl2017")
    parser.add_argument("--budget", type=int, default=330)
    parser.add_argument("--participants", type=int, default=10)
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        ds = Path(tmp) / "corl2017"
        import_study("iact-corl2017", args.logs, ds, only=[f"corl2017-p*-{t}-*" for t in TASKS])
        population = Population("rational", (), "corl2017", 0, args.participants, TASKS)
        jobs = population.jobs({}) * 11  # one generation of the default popsize
        start = time.perf_counter()
        list(make_executor("process", args.jobs).map_ordered(simulate, jobs))
        base_rate = len(jobs) / (time.perf_counter() - start)
        request = CalibrationRequest(
            dataset=ds,
            out=Path(tmp) / "cal",
            tasks=TASKS,
            participants=args.participants,
            budget=args.budget,
            jobs=args.jobs,
        )
        start = time.perf_counter()
        result = calibrate(request)
        wall = time.perf_counter() - start
    per_eval = len(TASKS) * args.participants
    sessions = (result.evaluations + 1) * per_eval + 2 * per_eval  # + best, + both conditions
    rate = sessions / wall
    print(f"baseline: {len(jobs)} sessions simulated at {base_rate:.2f} sessions/s")
    print(
        f"calibration: {result.evaluations} evaluations, loss {result.loss:.3f}, "
        f"{sessions} sessions in {wall / 60:.1f} min ({rate:.2f} sessions/s; target <= 30 min "
        f"at budget 330 on 2 cores)"
    )
    print(f"calibration / bare simulation, sessions per second: {rate / base_rate:.2f}")


if __name__ == "__main__":
    main()
