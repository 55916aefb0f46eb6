"""Recording overhead: `phri record` with `none` vs a bare `mujoco.mj_step` loop, same run.

Records one simulated session of DURATION_S seconds (MuJoCo physics at 1 kHz, simulated human,
Kalman hand predictor, MCAP + Parquet output, durable and hashed as `phri record` does) and
divides its wall time by that of a plain Python loop calling `mujoco.mj_step` on the same model
for the same number of steps. Both are measured twice in the same run, interleaved: on every
core the process may use (the steps table is written in a thread beside the summary) and pinned
to one core (`os.sched_setaffinity`, as ``taskset -c 0``). Best of REPEATS each.
Target: ratio <= 3.0 on both. Run: python benchmarks/record_overhead.py [duration_s]
"""

from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import mujoco

from phri_data.recorders.config import RecordConfig
from phri_data.recorders.outcome import record_session
from phri_data.robot.world import ArmWorld
from phri_data.tasks import TASKS

TARGET = 3.0
REPEATS = 4


def bare_loop(n_steps: int) -> float:
    world = ArmWorld()
    world.reset(TASKS.get("cup").start_q_rad)
    start = time.perf_counter()
    for _ in range(n_steps):
        mujoco.mj_step(world.model, world.data)
    return time.perf_counter() - start


def record(duration_s: float, out: Path) -> float:
    config = RecordConfig(task="cup", learner="none", human="rational", duration_s=duration_s)
    (out / "sessions").mkdir(parents=True)
    (out / "tables" / "steps").mkdir(parents=True)
    start = time.perf_counter()
    outcome, _ = record_session(config.session_configs()[0], out)
    elapsed = time.perf_counter() - start
    if outcome.error:
        raise SystemExit(outcome.error)
    return elapsed


def measure(duration_s: float, tmp: Path, label: str) -> tuple[float, float]:
    """(best record time, best bare-loop time) under the current CPU affinity."""
    n_steps = round(duration_s * 1000)
    record(1.0, tmp / f"warmup-{label}")
    runs = [(record(duration_s, tmp / f"{label}-{i}"), bare_loop(n_steps)) for i in range(REPEATS)]
    return min(r for r, _ in runs), min(b for _, b in runs)  # interleaved: the same conditions


def main() -> None:
    duration_s = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    n_steps = round(duration_s * 1000)
    cpus = sorted(os.sched_getaffinity(0))
    with tempfile.TemporaryDirectory() as tmp:
        rec_all, bare_all = measure(duration_s, Path(tmp), "all")
        os.sched_setaffinity(0, {cpus[0]})
        rec_one, bare_one = measure(duration_s, Path(tmp), "one")
        os.sched_setaffinity(0, set(cpus))
    print(f"simulated {duration_s:.0f} s = {n_steps} physics steps")
    rows = ((f"{len(cpus)} cores", rec_all, bare_all), ("1 core", rec_one, bare_one))
    for where, rec, bare in rows:
        print(
            f"{where:>8}: bare mj_step loop {bare:7.3f} s ({bare / n_steps * 1e6:.2f} us/step), "
            f"phri record (none) {rec:7.3f} s ({rec / n_steps * 1e6:.2f} us/step), "
            f"ratio {rec / bare:.2f}"
        )
    ratio_all, ratio_one = rec_all / bare_all, rec_one / bare_one
    ok = max(ratio_all, ratio_one) <= TARGET
    print(
        f"ratio record / bare = {ratio_all:.2f} ({len(cpus)} cores), {ratio_one:.2f} (1 core)  "
        f"(target <= {TARGET} on both: {'PASS' if ok else 'FAIL'})"
    )


if __name__ == "__main__":
    main()
