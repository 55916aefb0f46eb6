"""MCTS benchmark: option-sequence simulations per second on the `tabletop` task model.

`search` (`phri_data.learners.options.mcts`: UCB1 selection, expansion, random rollout,
backup) runs ``--iterations`` simulations on the task's option-sequence model
(`TabletopModel` under θ*: the planned options' rewards, no physics) ``--repeats`` times; the
baseline is the same number of plain random rollouts of the same model (uniform options, one
draw per choice, no tree). Printed: the median wall time of each, simulations per second, the
options per simulation and option steps per second (MCTS learns to run the whole task, random
rollouts mostly stop early at ``home``, so the per-step ratio is the tree's own overhead), the
simulations MCTS needs until its greedy sequence is the exhaustive search's optimum and stays it
for 50 more (median and largest over ``--seeds`` seeds) and their wall time against the 0.5 s
decision pause of an option; the last line is the ratio of MCTS simulations per second to random
rollouts per second. Wall times suffer on a shared host.

    python benchmarks/mcts_speed.py [--iterations 2000] [--repeats 5] [--seeds 20]
"""

from __future__ import annotations

import os

# One BLAS thread: the arrays here are tiny (set before numpy loads; an explicit setting wins).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from phri_data.learners.options.mcts import OptionTree, search  # noqa: E402
from phri_data.planning.options import OptionPlanner, TabletopModel, best_sequence  # noqa: E402
from phri_data.robot.kinematics import ArmKinematics  # noqa: E402
from phri_data.tasks.tabletop import TABLETOP, TableState  # noqa: E402

PAUSE_S = TABLETOP.pause_s


def _random_rollouts(model: TabletopModel, n: int, rng: np.random.Generator) -> int:
    """n uniform-random episodes of the model; the option steps they took."""
    steps = 0
    for _ in range(n):
        state, options = model.initial(), model.available(model.initial())
        while options:
            option = options[min(int(rng.random() * len(options)), len(options) - 1)]
            state, _ = model.step(state, option)
            steps += 1
            options = model.available(state)
    return steps


class _Counted:
    """The model, counting its option steps."""

    def __init__(self, model: TabletopModel) -> None:
        self.model, self.steps = model, 0

    def initial(self) -> TableState:
        return self.model.initial()

    def available(self, state: TableState) -> tuple[str, ...]:
        return self.model.available(state)

    def step(self, state: TableState, option: str) -> tuple[TableState, float]:
        self.steps += 1
        return self.model.step(state, option)


def _median_s(run: object, repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()  # type: ignore[operator]
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _iterations_to_optimum(model: TabletopModel, seed: int, most: int = 2000) -> int:
    """Simulations after which the greedy sequence is the optimum and stays it for 50 more."""
    optimum = best_sequence(model)[0]
    tree, rng, since = OptionTree(), np.random.default_rng(seed), None
    for i in range(1, most + 1):
        sequence = search(model, 1, rng, tree=tree).sequence
        if sequence != optimum:
            since = None
        elif since is None:
            since = i
        if since is not None and i - since >= 50:
            return since
    return most


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=2000, help="simulations per timing")
    parser.add_argument("--repeats", type=int, default=5, help="timings (the median is shown)")
    parser.add_argument("--seeds", type=int, default=20, help="seeds of the optimum search")
    args = parser.parse_args()
    model = TabletopModel(OptionPlanner(TABLETOP, ArmKinematics()), TABLETOP.theta_star)
    optimum, value = best_sequence(model)  # also fills the planner's path-length cache
    n = args.iterations
    search(model, 200, np.random.default_rng(0))  # warm-up, not timed
    mcts_s = _median_s(lambda: search(model, n, np.random.default_rng(1)), args.repeats)
    rand_s = _median_s(lambda: _random_rollouts(model, n, np.random.default_rng(1)), args.repeats)
    mcts_rate, rand_rate = n / mcts_s, n / rand_s
    counted = _Counted(model)
    search(counted, n, np.random.default_rng(1))
    mcts_steps = counted.steps
    rand_steps = _random_rollouts(model, n, np.random.default_rng(1))
    print(f"tabletop model: optimum {' > '.join(optimum)} (return {value:.3f})")
    print(f"{'':18} {'median s':>9} {'per second':>11} {'options each':>13} {'options/s':>10}")
    for label, sec, steps in (
        ("MCTS simulations", mcts_s, mcts_steps),
        ("random rollouts", rand_s, rand_steps),
    ):
        print(f"{label:18} {sec:9.3f} {n / sec:11.0f} {steps / n:13.2f} {steps / sec:10.0f}")
    print(
        f"per option step, MCTS / random: {(mcts_steps / mcts_s) / (rand_steps / rand_s):.2f} "
        "(MCTS learns to finish the task, so its simulations are longer)"
    )
    needed = [_iterations_to_optimum(model, seed) for seed in range(args.seeds)]
    median_needed = statistics.median(needed)
    print(
        f"simulations to the optimum over {args.seeds} seeds: median {median_needed:.0f}, "
        f"largest {max(needed)}; at {mcts_rate:.0f}/s that is {median_needed / mcts_rate:.3f} s "
        f"({median_needed / mcts_rate / PAUSE_S:.1%} of a {PAUSE_S} s decision pause)"
    )
    print(
        f"MCTS simulations per second / random rollouts per second of the same model: "
        f"{mcts_rate / rand_rate:.2f}"
    )


if __name__ == "__main__":
    main()
