"""Replay (open-loop) scoring of a learner on a recorded session (docs/metrics.md).

The session's logged interaction samples (`phri_data.learners.observations.interaction_samples`,
10 Hz, exactly what the online learner saw) are fed to a fresh learner, reset on the session's
task. Nothing is simulated: the human does not react to what the learner would have done, so
only what the learner *learned and planned* is scored honestly:

* ``final_regret``  = θ*ᵀΦ(ξ(θ̂_final)) − θ*ᵀΦ(ξ*), ξ(θ̂) the plan from the task's start under θ̂;
* ``theta_angle_rad``, ``theta_l2`` of the final θ̂ against θ*;
* ``weight_path`` and ``undo_count`` over θ̂(t).

Effort, interaction time, corrections, costs and executed regret describe what the *logged*
human and robot did, not the learner: they are null (`REPLAY_METRICS` lists the scored ones).
A learner without a weight estimate (``theta_`` None) gets null θ metrics and final regret.

A session's comparisons, demonstrations and e-stops (`phri_data.schema.feedback`) reach a
`FeedbackLearner` in time order with the samples: a record whose feedback reached the robot
(`feedback_time_ns`) at or before a sample's time comes before it; the rest after the last
sample. Other learners get the corrections only, as online.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, Final

import numpy as np
from numpy.typing import NDArray

from phri_data import metrics
from phri_data.learners.base import FeedbackLearner, Learner, LearnerContext, Observation
from phri_data.planning.trajectory import Trajectory
from phri_data.schema.feedback import Feedback, feedback_time_ns

Array = NDArray[np.float64]

REPLAY_METRICS: Final = ("final_regret", "theta_angle_rad", "theta_l2", "weight_path", "undo_count")
"""Metric columns a replay evaluation reports (the others are null)."""


@dataclass(frozen=True)
class ScoredRun:
    """One learner on one session: metric values (every `METRIC_COLUMNS` key, None = not
    reported), the times t_s (K+1,) s of θ̂ (0 = after reset, then every interaction sample)
    and θ̂ there (K+1, F), or None for a learner without a weight estimate."""

    metrics: dict[str, Any]
    t_s: Array
    theta: Array | None


def replay_learner(
    learner: Learner,
    context: LearnerContext,
    observations: Sequence[Observation],
    theta_star: Array,
    rng: np.random.Generator,
    scoring: LearnerContext | None = None,
    feedback: Sequence[Feedback] = (),
) -> ScoredRun:
    """Reset `learner` on `context`, feed it `observations` in order and score it (see module).

    theta_star (F,) is the session's true weight vector (cost form); scoring: the context
    whose planner the scores plan with (None: `context`; a context that replays logged plans
    gives the profile's own planner here); feedback: the session's other feedback records.
    The θ̂ history has one entry after reset, then one per sample and per feedback record given.
    """
    shared = scoring is None or scoring is context  # one plan cache for both
    context = memoized_full_plans(context)
    scoring = context if shared or scoring is None else memoized_full_plans(scoring)
    learner.reset(context, rng)
    t_s = [0.0]
    history: list[Array | None] = [_copy(learner.theta_)]
    feeder = learner if isinstance(learner, FeedbackLearner) else None
    for item in _in_time_order(observations, feedback if feeder is not None else ()):
        if isinstance(item, Observation):
            learner.observe(item)
            t_s.append(item.t_s)
        elif feeder is not None:  # records are merged in for a FeedbackLearner only
            feeder.observe_feedback(item)
            t_s.append(feedback_time_ns(item) / 1e9)
        learner.plan()  # a plan-following learner's plan is part of what it is scored on
        history.append(_copy(learner.theta_))
    row: dict[str, Any] = {name: None for name in metrics.METRIC_COLUMNS}
    thetas = None
    if all(h is not None for h in history):
        thetas = np.array(history, dtype=np.float64)
        row.update(theta_scores(scoring, thetas, np.asarray(theta_star, dtype=np.float64)))
    return ScoredRun(metrics=row, t_s=np.array(t_s, dtype=np.float64), theta=thetas)


def theta_scores(context: LearnerContext, thetas: Array, theta_star: Array) -> dict[str, Any]:
    """final_regret, θ errors, weight path and undo count of an estimate history (K, F)."""
    final = thetas[-1]
    phi_opt = context.start_plan_features(theta_star)
    phi_final = context.start_plan_features(final)
    return {
        "final_regret": metrics.regret(theta_star, phi_final, phi_opt),
        "theta_angle_rad": metrics.theta_angle_rad(final, theta_star),
        "theta_l2": metrics.theta_l2(final, theta_star),
        "weight_path": metrics.weight_path(thetas),
        "undo_count": metrics.undo_count(thetas, theta_star),
    }


def memoized_full_plans(context: LearnerContext) -> LearnerContext:
    """`context` whose full plans (from the task's start at t = 0, not warm-started) are
    computed once per θ: the planner is deterministic, so a learner's initial plan under θ0,
    the final plan under θ̂ (often θ0 or the clip θ_max) and the optimal plan under θ* are
    shared within one replay. Replans from the current state are never cached."""
    cache: dict[bytes, Trajectory] = {}
    inner = context.plan

    def plan(
        theta: Array, q_start: Array | None, t_start_s: float, warm: Trajectory | None = None
    ) -> Trajectory:
        if q_start is not None or t_start_s != 0.0 or warm is not None:
            if warm is None:
                return inner(theta, q_start, t_start_s)
            return inner(theta, q_start, t_start_s, warm)
        key = np.asarray(theta, dtype=np.float64).tobytes()
        if key not in cache:
            cache[key] = inner(theta, None, 0.0)
        return cache[key]

    return dataclasses.replace(context, plan=plan)


def _in_time_order(
    observations: Sequence[Observation], feedback: Sequence[Feedback]
) -> list[Observation | Feedback]:
    """Samples and feedback records merged by time; a record at a sample's time goes first."""
    keyed: list[tuple[int, int, int, Observation | Feedback]] = [
        (round(obs.t_s * 1e9), 1, i, obs) for i, obs in enumerate(observations)
    ]
    keyed += [(feedback_time_ns(rec), 0, i, rec) for i, rec in enumerate(feedback)]
    return [item for *_, item in sorted(keyed, key=lambda k: k[:3])]


def _copy(theta: Array | None) -> Array | None:
    return None if theta is None else np.array(theta, dtype=np.float64)
