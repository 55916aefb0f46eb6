"""MPC learning curve: final normalised distance to the goal per iteration, on the task model.

`model_iteration_curve` (phri_data/learners/rl/mpc_curve.py): K iterations (episodes) of the
task on its own virtual impedance model with the task's reference human plus 2 N force noise,
for `mpc` (the iLQR-MPC alone), `gp-q` and `mpc-gp-q` (pre-trained on the noise-free model
before the first iteration), each carrying what it learnt from one iteration to the next. Per
iteration the distance to the goal after the last RL step over the distance at the start. No
arm, no simulated person. Printed: a table of the curves, each learner's mean over the
iterations, and as the last line the ratio of mpc-gp-q's mean to gp-q's (lower: the guidance
helps).

    python benchmarks/mpc_curve.py [--task reach] [--iterations 10] [--seed 0]
"""

from __future__ import annotations

import os

# One BLAS thread: the products here are tiny, and idle OpenBLAS worker threads spin and double
# the CPU time on a shared host (set before numpy loads; an explicit setting wins).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402

import numpy as np  # noqa: E402

from phri_data.learners.rl.mpc_curve import CURVE_LEARNERS, model_iteration_curve  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="reach", help="reach or transport")
    parser.add_argument("--iterations", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    curves = model_iteration_curve(args.task, args.iterations, seed=args.seed)
    print(f"{args.task}: final ‖p − goal‖ / ‖p0 − goal‖ per iteration (task model, 2 N noise)")
    print(f"{'iteration':>9} " + " ".join(f"{name:>9}" for name in CURVE_LEARNERS))
    for k in range(args.iterations):
        print(f"{k:>9} " + " ".join(f"{curves[name][k]:>9.4f}" for name in CURVE_LEARNERS))
    print(f"{'mean':>9} " + " ".join(f"{np.mean(curves[n]):>9.4f}" for n in CURVE_LEARNERS))
    ratio = float(np.mean(curves["mpc-gp-q"]) / np.mean(curves["gp-q"]))
    print(f"ratio mpc-gp-q / gp-q mean final distance {ratio:.3f}")


if __name__ == "__main__":
    main()
