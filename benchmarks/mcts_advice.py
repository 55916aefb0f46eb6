"""MCTS with and without advice on `tabletop`: episodes to success and return per episode.

Campaigns as ``phri record --task tabletop --learner mcts --episodes K`` makes them (one
participant per campaign, the learner's tree carried from episode to episode), simulated on
the arm in memory (`run_session`, as ``phri evaluate --mode closed-loop`` re-simulates them),
for each ``feedback_probability`` of ``--probabilities`` (advice right with probability
``--accuracy``, heard 0.3 s after the question). An episode succeeds when the sessions row's
``task_cost`` (unplaced objects + untidy table + distance from home, m) is at most the task's
3 cm tolerance. Printed per setting: campaigns that succeeded, the episodes run until the
first success, that one included (a campaign without one counts K), their mean, and the success
rate and mean ``episode_return`` per block of episodes; the last line is the ratio of the mean
episodes until success without advice (the first setting) to that of the second setting.

    python benchmarks/mcts_advice.py [--participants 6] [--episodes 25] [--probabilities 0,0.5]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from phri_data.learners import Learner  # noqa: E402
from phri_data.recorders.config import SessionConfig  # noqa: E402
from phri_data.recorders.session import run_session  # noqa: E402
from phri_data.recorders.summary import session_summary  # noqa: E402
from phri_data.tasks.tabletop import TABLETOP  # noqa: E402

BLOCK = 5
"""Episodes per printed block of returns."""


def campaign(
    index: int, episodes: int, probability: float, accuracy: float, seed: int
) -> list[tuple[float, bool]]:
    """(episode_return, success) of every episode of campaign `index`."""
    params = (("feedback_probability", f"{probability:g}"), ("advice_accuracy", f"{accuracy:g}"))
    learner: Learner | None = None
    out = []
    for e in range(episodes):
        cfg = SessionConfig(
            session_id=f"tabletop-mcts-rational-s{seed}-{index:04d}-e{e:03d}",
            index=index,
            task="tabletop",
            learner="mcts",
            human="rational",
            seed=seed,
            learner_params=params,
            campaign_id=f"tabletop-mcts-rational-s{seed}-{index:04d}",
            episode=e,
        )
        run = run_session(cfg, None, learner=learner)
        learner = run.setup.learner
        assert run.trace is not None
        row = session_summary(run.setup, run.trace, run.steps, run.q_final)
        out.append((float(row["episode_return"]), row["task_cost"] <= TABLETOP.tolerance_m))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--participants", type=int, default=6, help="campaigns per setting")
    parser.add_argument("--episodes", type=int, default=25, help="episodes per campaign")
    parser.add_argument("--probabilities", default="0,0.5", help="feedback_probability values")
    parser.add_argument("--accuracy", type=float, default=0.9, help="advice_accuracy")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    probabilities = [float(p) for p in args.probabilities.split(",")]
    k = args.episodes
    means = []
    print(f"{args.participants} campaigns x {k} episodes, advice right with p = {args.accuracy}")
    for probability in probabilities:
        t0 = time.perf_counter()
        runs = [
            campaign(i, k, probability, args.accuracy, args.seed) for i in range(args.participants)
        ]
        firsts = [next((e + 1 for e, (_, ok) in enumerate(r) if ok), k) for r in runs]
        returns = np.array([[ret for ret, _ in r] for r in runs])
        success = np.array([[ok for _, ok in r] for r in runs])
        means.append(float(np.mean(firsts)))
        done = int(success.any(axis=1).sum())
        print(
            f"\nfeedback_probability {probability:g}: {done}/{len(runs)} campaigns succeeded; "
            f"episodes until the first success {firsts}, mean {means[-1]:.1f} "
            f"({time.perf_counter() - t0:.0f} s)"
        )
        print(f"  {'episodes':>9} {'success rate':>13} {'mean return':>12}")
        for lo in range(0, k, BLOCK):
            hi = min(lo + BLOCK, k)
            print(
                f"  {f'{lo}-{hi - 1}':>9} {success[:, lo:hi].mean():13.2f} "
                f"{returns[:, lo:hi].mean():12.3f}"
            )
    if len(means) >= 2:
        print(
            f"\nmean episodes to success, feedback_probability {probabilities[0]:g} / "
            f"{probabilities[1]:g}: {means[0] / means[1]:.2f}"
        )


if __name__ == "__main__":
    main()
