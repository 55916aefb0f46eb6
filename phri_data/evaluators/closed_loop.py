"""Closed-loop scoring: re-simulate a recorded session with another learner (docs/metrics.md).

The session's stored `SessionConfig` (``config_json``: task, human model + parameters, seed,
rates) is re-run in memory (`run_session(config, None)`, no file written) with only the learner
swapped. The simulated participant, its noise and the sensor noise are the same draws as in the
recording (the learner is not part of the seed, `phri_data.recorders.config`), so learners are
compared on the same participants: a paired design. Re-simulating with the recorded learner
reproduces the recorded session exactly. Every metric of `METRIC_COLUMNS` is scored by
`session_summary`, from what happened.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from phri_data import metrics
from phri_data.errors import EvaluationError
from phri_data.evaluators.replay import ScoredRun
from phri_data.learners import Learner
from phri_data.recorders.config import SessionConfig


def closed_loop_learner(
    config: SessionConfig,
    learner: str,
    learner_params: tuple[tuple[str, str], ...] = (),
    previous: Learner | None = None,
) -> tuple[ScoredRun, Learner]:
    """Re-simulate `config` with `learner` and score it; θ̂(t) on the interaction-sample grid.

    The learner runs with `learner_params`; when none are given and it is the recorded learner,
    with the recorded ones (so the recording is reproduced exactly), otherwise its defaults.

    The θ̂ history is given at t = 0 and at the end of every interaction sample (s), forward
    filled from the learner's change points; None for a learner without a weight estimate.
    ``previous``: the learner object the campaign's previous episode left (an episode after the
    first, `config.episode` > 0), which this episode continues; the learner is returned for
    the next episode. The session is re-simulated under its own protocol (``config.protocol``;
    `dataclasses.replace` it for another).
    """
    from phri_data.recorders.session import run_session
    from phri_data.recorders.summary import session_summary

    params = learner_params
    if not params and learner == config.learner:
        params = config.learner_params
    cfg = dataclasses.replace(config, learner=learner, learner_params=params)
    run = run_session(cfg, None, learner=previous)
    trace = run.trace
    if trace is None:
        raise EvaluationError(f"session {cfg.session_id}: the simulation produced no trace")
    summary = session_summary(run.setup, trace, run.steps, run.q_final)
    row = {name: summary[name] for name in metrics.METRIC_COLUMNS}
    t_ns = np.array([0, *trace.sample_t_ns], dtype=np.int64)
    t_s = t_ns.astype(np.float64) / 1e9
    if not trace.theta or any(th.size == 0 for th in trace.theta):
        return ScoredRun(metrics=row, t_s=t_s, theta=None), run.setup.learner
    change_ns = np.array(trace.theta_t_ns, dtype=np.int64)
    idx = np.searchsorted(change_ns, t_ns, side="right") - 1
    history = np.array(trace.theta, dtype=np.float64)
    scored = ScoredRun(metrics=row, t_s=t_s, theta=history[np.clip(idx, 0, None)])
    return scored, run.setup.learner
