"""corrections.parquet's theta_after: θ̂ once the learner processed the correction, for
``rrc`` (it updates on the first quiet sample) as for learners that update during it."""

from __future__ import annotations

import numpy as np

from phri_data.recorders.config import RecordConfig
from phri_data.recorders.session import run_session
from phri_data.recorders.summary import SessionTrace


def _trace(learner: str) -> SessionTrace:
    config = RecordConfig(task="cup", learner=learner, human="rational").session_configs()[0]
    trace = run_session(config, None).trace
    assert trace is not None and len(trace.corrections) >= 2
    return trace


def test_rrc_theta_after_is_the_update_of_its_correction() -> None:
    trace = _trace("rrc")
    logged = [t.tolist() for t in trace.theta]
    for c in trace.corrections:
        # the cup weight rises on every correction of this session (θ* = 1 > θ̂)
        assert c.theta_after[1] > c.theta_before[1] + 0.01, (c.theta_before, c.theta_after)
        assert c.theta_after.tolist() in logged  # and is the θ̂ the learner planned with
    for before, after in zip(trace.corrections, trace.corrections[1:], strict=False):
        assert np.array_equal(before.theta_after, after.theta_before)  # nothing between


def test_map_theta_after_is_the_last_theta_logged_by_its_end() -> None:
    trace = _trace("map")
    times = np.array(trace.theta_t_ns)
    for c in trace.corrections:
        last = trace.theta[int(np.searchsorted(times, c.t_end_ns, side="right")) - 1]
        assert np.array_equal(c.theta_after, last)
    assert any(not np.array_equal(c.theta_after, c.theta_before) for c in trace.corrections)
