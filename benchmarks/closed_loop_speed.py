"""Closed-loop evaluation throughput: simulated sessions per second of `none`, `map`, `qmdp`.

For each study task (``--tasks``, default the CoRL 2017 cup, table, laptop and the HRI 2018
cup-table, hri-table; ``human``, the familiarisation task, on request) records ``--sessions``
sessions with learner ``none`` (``phri record``'s `record_dataset`: simulation, MCAP, Parquet,
manifest; in this process) into a temporary dataset: the baseline, recorded sessions per
second. Then re-simulates each recorded session's stored config with ``none``, ``map`` and
``qmdp`` through the evaluator's own function
(`phri_data.evaluators.closed_loop.closed_loop_learner`, what ``phri evaluate --mode
closed-loop`` runs per job: the session in memory, no file written, every metric scored), in
this process (one core, one BLAS thread), and prints sessions per second and the ratio to the
recording's. Each figure is the best of ``--repeats`` rounds, a round being one recording and
one pass per learner, interleaved so that a busy host slows them alike. One untimed session
per task first fills the per-process plan memo (the θ0 and θ* plans every session of a task
shares), for recording and evaluation alike.

The last line is the slowest learner's throughput relative to recording, over every task,
with the target >= 0.5: a closed-loop evaluation re-runs the recording's physics, human and
hand prediction but writes nothing (``none`` runs at ~1.5-2.5x the recording's rate), so a
learner at half the recording's rate spends about as long replanning as the whole simulation
takes; the calibration's thousands of closed-loop sessions should not wait on the learner
longer than that. Exit status 0 either way.

    python benchmarks/closed_loop_speed.py [--tasks cup,table,laptop,cup-table,hri-table]
        [--sessions 2] [--repeats 2] [--learners none,map,qmdp]
"""

from __future__ import annotations

import os

# One BLAS thread, as under the `phri` CLI (set before numpy loads; an explicit setting wins).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from phri_data.datasets.reader import open_dataset  # noqa: E402
from phri_data.evaluators.closed_loop import closed_loop_learner  # noqa: E402
from phri_data.recorders.config import RecordConfig, SessionConfig  # noqa: E402
from phri_data.recorders.record import record_dataset  # noqa: E402

TARGET_RATIO = 0.5


def _record(task: str, sessions: int, seed: int, out: Path) -> float:
    """Seconds to record `sessions` `none` sessions of `task` into the new dataset `out`."""
    t0 = time.perf_counter()
    record_dataset(
        [RecordConfig(task=task, learner="none", human="rational", sessions=sessions, seed=seed)],
        out,
    )
    return time.perf_counter() - t0


def _closed_loop(configs: list[SessionConfig], learner: str) -> float:
    """Seconds to re-simulate and score every config with `learner`."""
    t0 = time.perf_counter()
    for config in configs:
        closed_loop_learner(config, learner)
    return time.perf_counter() - t0


def bench_task(
    task: str, root: Path, sessions: int, repeats: int, seed: int, learners: list[str]
) -> dict[str, float]:
    """Sessions per second of recording and of each learner's closed loop on `task`: the
    best of `repeats` rounds, each round one recording and one pass per learner (interleaved,
    so that a busy host slows both alike)."""
    _record(task, 1, seed + 1, root / f"{task}-warm")  # plan memo, imports: not timed
    best = {"record": _record(task, sessions, seed, root / f"{task}-0")}
    ds = open_dataset(root / f"{task}-0")
    configs = [ds.config(entry.session_id) for entry in ds.sessions]
    for learner in learners:
        closed_loop_learner(configs[0], learner)  # its θ0 plan in the memo
    for r in range(repeats):
        if r > 0:
            best["record"] = min(
                best["record"], _record(task, sessions, seed, root / f"{task}-{r}")
            )
        for learner in learners:
            elapsed = _closed_loop(configs, learner)
            best[learner] = min(best.get(learner, elapsed), elapsed)
    return {name: sessions / seconds for name, seconds in best.items()}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", default="cup,table,laptop,cup-table,hri-table")
    parser.add_argument("--learners", default="none,map,qmdp")
    parser.add_argument("--sessions", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    learners = args.learners.split(",")
    print("simulated sessions per second, one process (ratio to record in brackets)")
    print(f"{'task':10s} {'record':>8s} " + " ".join(f"{name:>15s}" for name in learners))
    worst: tuple[float, str, str] | None = None
    with tempfile.TemporaryDirectory() as tmp:
        for task in args.tasks.split(","):
            rates = bench_task(task, Path(tmp), args.sessions, args.repeats, args.seed, learners)
            cells = []
            for name in learners:
                ratio = rates[name] / rates["record"]
                cells.append(f"{rates[name]:7.2f} ({ratio:5.2f})")
                if name != "none" and (worst is None or ratio < worst[0]):
                    worst = (ratio, task, name)
            print(f"{task:10s} {rates['record']:8.2f} " + " ".join(f"{c:>15s}" for c in cells))
    assert worst is not None, "no learner other than none was timed"
    ratio, task, name = worst
    verdict = "PASS" if ratio >= TARGET_RATIO else "FAIL"
    print(
        f"slowest closed loop: {name} on {task}, {ratio:.2f}x record sessions/s "
        f"(target >= {TARGET_RATIO}x): {verdict}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
