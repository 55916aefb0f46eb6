"""Replay-evaluation speed: one recorded 15 s session replayed with `map`, replans included.

For each study task (``--tasks``, default cup, table, laptop) records one 15 s session with
learner ``map`` into a temporary dataset and times the recording (simulation + MCAP +
Parquet). Then times the replay job of that session with ``map``
(`phri_data.evaluators.jobs.run_job`: read the steps table, build the 10 Hz
interaction samples, reset the learner, observe every sample with its deformations and
replans, and score it, including the two full plans final regret needs), in this one process
(one core), median of ``--repeats``. Prints per session the replay time, its ratio to the 15 s
simulated duration (target <= 1/20, PASS/FAIL; exit status 0 either way), its ratio to the
recording time, the number of replans and θ̂ updates and, for reference, the whole
`evaluate()` call (statistics, plots, report, in-process). Replay time is almost all replanning
(the study planner's `TrajectoryOptimizer` runs), so it scales with the number of corrections
in the session; the keep-out task (laptop) is the slowest per replan. The last line is the
slowest task's replay time over the simulated duration, with the target and PASS/FAIL.

    python benchmarks/evaluate_speed.py [--tasks cup,table,laptop] [--repeats 3]
"""

from __future__ import annotations

import os

# One BLAS thread, as under the `phri` CLI (set before numpy loads; an explicit setting wins).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import itertools  # noqa: E402
import statistics  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from phri_data.datasets.reader import open_dataset  # noqa: E402
from phri_data.evaluators.evaluate import check_sessions, evaluate, plan_jobs  # noqa: E402
from phri_data.evaluators.jobs import run_job  # noqa: E402
from phri_data.learners.observations import interaction_samples  # noqa: E402
from phri_data.recorders.config import RecordConfig  # noqa: E402
from phri_data.recorders.record import record_dataset  # noqa: E402

DURATION_S = 15.0
TARGET_RATIO = 1.0 / 20.0


def bench_task(task: str, root: Path, repeats: int, seed: int) -> dict[str, float | int | str]:
    """Record one 15 s `map` session of `task` under `root` and time its replay with `map`."""
    config = RecordConfig(task=task, learner="map", human="rational", seed=seed)
    t0 = time.perf_counter()
    record_dataset([config], root / task)
    record_s = time.perf_counter() - t0
    ds = open_dataset(root / task)
    valid, _ = check_sessions(ds, "replay", False)
    (job,), _ = plan_jobs(ds, valid, ["map"], "replay")
    times, outcome = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        outcome, _ = run_job(job)
        times.append(time.perf_counter() - t0)
    assert outcome is not None and not outcome.error, outcome
    theta = outcome.theta or []
    interacting = sum(o.interacting for o in interaction_samples(ds.steps(job.session_id)))
    t0 = time.perf_counter()
    evaluate(ds, ["map"], "replay", root / f"{task}-evaluation", jobs=1, n_resamples=999)
    return {
        "session": job.session_id,
        "record_s": record_s,
        "replay_s": statistics.median(times),
        "updates": sum(1 for a, b in itertools.pairwise(theta) if a != b),
        "interacting": interacting,
        "evaluate_s": time.perf_counter() - t0,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", default="cup,table,laptop")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(
        f"{'session':30s} {'record s':>9s} {'replay s':>9s} {'replans':>8s} {'updates':>8s} "
        f"{'evaluate s':>10s} {'replay/15s':>10s} {'replay/record':>13s}"
    )
    worst: tuple[float, str] | None = None
    with tempfile.TemporaryDirectory() as tmp:
        for task in args.tasks.split(","):
            r = bench_task(task, Path(tmp), args.repeats, args.seed)
            ratio = float(r["replay_s"]) / DURATION_S
            verdict = "PASS" if ratio <= TARGET_RATIO else "FAIL"
            print(
                f"{r['session']!s:30s} {r['record_s']:9.3f} {r['replay_s']:9.3f} "
                f"{r['interacting']:8d} {r['updates']:8d} {r['evaluate_s']:10.3f} {ratio:10.4f} "
                f"{float(r['replay_s']) / float(r['record_s']):13.4f}  {verdict}"
            )
            if worst is None or ratio > worst[0]:
                worst = (ratio, task)
    print(
        "replans = interaction samples (map deforms, updates and replans on each), "
        "updates = those that changed θ̂"
    )
    assert worst is not None, "no task was timed"
    ratio, task = worst
    verdict = "PASS" if ratio <= TARGET_RATIO else "FAIL"
    print(
        f"slowest replay: {task}, {ratio:.4f} of the {DURATION_S:.0f} s simulated duration "
        f"(target <= {TARGET_RATIO:.2f}, {TARGET_RATIO * DURATION_S:.2f} s): {verdict}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
