"""Robustness of the CoRL 2017 scientific check: its pass rate over disjoint seed blocks.

Runs `run_scientific_check` (10 simulated participants per task, map vs none, closed loop)
once per seed block ``--blocks`` (default 0 1 2 3 4; session i of block s draws from
``SeedSequence([s, i])``, so the blocks share no participant) and prints, per block, the
verdict and the weakest task × metric with the lower bound of its 95 % CI of the geometric mean
ratio none/map (the criterion is that bound > 1; a bound near 1 would be a knife edge).
It also prints the mean final task weight ``map`` learned over θ* per task (criterion ≥ 0.5).
The last line is the pass rate (target 5/5) and the smallest bound and weight share over all
blocks.
Always exits 0. About 1 minute per block on 2 cores.

    python benchmarks/scientific_check.py [--blocks 0 1 2 3 4] [--jobs 2]
"""

from __future__ import annotations

import argparse
import math
import tempfile
import time
from pathlib import Path

from phri_data.evaluators.scientific_check import run_scientific_check


def run(blocks: list[int], jobs: int) -> None:
    passed, bounds, learned = 0, [], []
    with tempfile.TemporaryDirectory() as tmp:
        for block in blocks:
            start = time.perf_counter()
            check = run_scientific_check(Path(tmp) / f"block-{block}", seed=block, jobs=jobs)
            weakest = check.weakest
            bound = math.nan if weakest is None or weakest.gm_ci is None else weakest.gm_ci[0]
            bounds.append(bound)
            passed += check.passed
            name = "-" if weakest is None else f"{weakest.task} {weakest.metric}"
            fractions = {w.task: w.mean_final / w.theta_star for w in check.learned}
            learned.append(min(fractions.values(), default=math.nan))
            shares = ", ".join(f"{t} {f:.2f}" for t, f in fractions.items())
            print(
                f"block {block}: {'PASS' if check.passed else 'FAIL'}; weakest {name}, "
                f"CI lower bound {bound:.3g}; learned / θ*: {shares} "
                f"({time.perf_counter() - start:.0f} s)",
                flush=True,
            )
    print(
        f"pass rate {passed}/{len(blocks)} = {passed / len(blocks):.2f}; "
        f"smallest CI lower bound {min(bounds):.3g} (criterion > 1); "
        f"smallest learned / θ* {min(learned):.2f} (criterion >= 0.5)"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--blocks", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    run(args.blocks, args.jobs)


if __name__ == "__main__":
    main()
