"""MPC benchmark: one receding-horizon iLQR solve per RL step against the 100 ms RL step.

The `mpc` learner's controller (`ImpedanceMPC`, crocoddyl box-DDP on the virtual impedance
model, default weights and horizon N = 20) drives the task's model with its reference human on
``reach`` and ``transport`` for ``--episodes`` episodes each, warm-started from the previous
step as in a session; every `ImpedanceMPC.solve` (building the horizon's LQR models, solving,
copying the solution out) is timed. Printed: the median and 95th-percentile wall time per solve
(ms), the CPU-time median, the iterations, the same for one whole `mpc-gp-q` agent step (MPC +
GP-Q update and selection) after pre-training, and as the last line the ratio of the median MPC
solve to the RL step dt = 100 ms; the target is ratio ≤ 0.1 (PASS/FAIL, exit status 0). Wall
times suffer on a shared host.

    python benchmarks/mpc_step.py [--episodes 5] [--seed 0]
"""

from __future__ import annotations

import os

# One BLAS thread: the products here are tiny, and idle OpenBLAS worker threads spin and double
# the CPU time on a shared host (set before numpy loads; an explicit setting wins).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from phri_data.learners.rl.human_action import HumanActionPredictor  # noqa: E402
from phri_data.learners.rl.mpc_gp_q import MPCGPQLearner  # noqa: E402
from phri_data.planning.mpc import ImpedanceMPC  # noqa: E402
from phri_data.tasks import TASKS, CollaborativeTask  # noqa: E402

TARGET_RATIO = 0.1


def _task(name: str) -> CollaborativeTask:
    task = TASKS.get(name)
    assert isinstance(task, CollaborativeTask)
    return task


def _time_mpc(task: CollaborativeTask, episodes: int) -> tuple[list[float], list[float], int]:
    """Wall and CPU seconds of every solve, and the most iterations of one solve."""
    mpc = ImpedanceMPC.for_task(task)
    predictor = HumanActionPredictor(dt_s=task.rl_dt_s)
    wall, cpu, most = [], [], 0
    for _ in range(episodes):
        mpc.reset()
        predictor.reset()
        state, a_h = task.initial_state(), np.zeros(3)
        for k in range(task.n_steps):
            predictor.update(a_h)
            a_hat, _ = predictor.predict()
            t0, c0 = time.perf_counter(), time.process_time()
            sol = mpc.solve(state, a_hat)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
            most = max(most, sol.iterations)
            a_h = task.human_force(state, k * task.rl_dt_s)
            state = task.step(state, sol.g_N - a_hat, a_h)
    return wall, cpu, most


def _time_agent(task: CollaborativeTask, episodes: int, seed: int) -> list[float]:
    """Wall seconds of every `mpc-gp-q` agent step after pre-training."""
    rng = np.random.default_rng(seed)
    agent = MPCGPQLearner().model_agent(task, rng, task.initial_state())
    wall = []
    for _ in range(episodes):
        agent.start_episode(rng)
        state, a_h = task.initial_state(), np.zeros(3)
        for k in range(task.n_steps):
            t0 = time.perf_counter()
            a_r = agent.step(state, a_h, 0.0)
            wall.append(time.perf_counter() - t0)
            a_h = task.human_force(state, k * task.rl_dt_s)
            state = task.step(state, a_r, a_h)
    return wall


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5, help="episodes per task")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    wall: list[float] = []
    rl_dt = 0.0
    print(f"{'task':>10} {'solves':>7} {'median ms':>10} {'p95 ms':>8} {'cpu ms':>8} {'iters':>6}")
    for name in ("reach", "transport"):
        task = _task(name)
        rl_dt = task.rl_dt_s
        w, c, most = _time_mpc(task, args.episodes)
        wall += w
        p95 = float(np.percentile(w, 95))
        print(
            f"{name:>10} {len(w):>7} {1e3 * statistics.median(w):>10.3f} {1e3 * p95:>8.3f} "
            f"{1e3 * statistics.median(c):>8.3f} {most:>6}"
        )
    for name in ("reach", "transport"):
        a = _time_agent(_task(name), args.episodes, args.seed)
        print(f"mpc-gp-q agent step on {name}: median {1e3 * statistics.median(a):.3f} ms")
    ratio = statistics.median(wall) / rl_dt
    verdict = "PASS" if ratio <= TARGET_RATIO else "FAIL"
    print(f"ratio MPC step / RL step {ratio:.4f} (target <= {TARGET_RATIO}) {verdict}")


if __name__ == "__main__":
    main()
