"""Recording overhead: `phri record` with `none` vs a bare `mujoco.mj_step` loop, same run.

Records one simulated session of DURATION_S seconds (MuJoCo physics at 1 kHz, simulated human,
Kalman hand predictor, MCAP + Parquet output) and divides its wall time by that of a plain
Python loop calling `mujoco.mj_step` on the same model for the same number of steps.
Target: ratio <= 3.0. Run: python benchmarks/record_overhead.py [duration_s]
"""

from __future__ import annotations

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


def main() -> None:
    duration_s = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    n_steps = round(duration_s * 1000)
    with tempfile.TemporaryDirectory() as tmp:
        record(1.0, Path(tmp) / "warmup")
        recorded = record(duration_s, Path(tmp) / "run")
    bare = min(bare_loop(n_steps) for _ in range(3))
    ratio = recorded / bare
    print(f"simulated {duration_s:.0f} s = {n_steps} physics steps")
    print(f"bare mj_step loop : {bare:8.3f} s  ({bare / n_steps * 1e6:.2f} us/step)")
    print(f"phri record (none): {recorded:8.3f} s  ({recorded / n_steps * 1e6:.2f} us/step)")
    print(
        f"ratio record / bare = {ratio:.2f}  (target <= {TARGET}: "
        f"{'PASS' if ratio <= TARGET else 'FAIL'})"
    )


if __name__ == "__main__":
    main()
