"""Offline replay sees what the online learner saw: same observations, same learned θ̂."""

from __future__ import annotations

import numpy as np

from phri_data.learners import LEARNERS
from phri_data.learners.observations import interaction_samples
from phri_data.recorders.config import RecordConfig
from phri_data.recorders.session import run_session
from phri_data.schema.records import concat_blocks


def test_replaying_map_on_its_own_session_reproduces_the_online_estimates() -> None:
    cfg = RecordConfig(
        task="table", learner="map", human="rational", seed=4, duration_s=6.0
    ).session_configs()[0]
    run = run_session(cfg, None)
    assert run.trace is not None
    observations = interaction_samples(concat_blocks(run.steps))
    online = run.trace
    assert [o.interacting for o in observations] == online.sample_interacting
    np.testing.assert_array_equal(
        np.array([o.tau_human_Nm for o in observations]), np.array(online.sample_tau)
    )
    learner = LEARNERS.get("map")()
    learner.reset(run.setup.context, np.random.default_rng(0))
    history = [learner.theta_.copy()]  # type: ignore[union-attr]
    for obs in observations:
        learner.observe(obs)
        if not np.array_equal(history[-1], learner.theta_):
            history.append(learner.theta_.copy())  # type: ignore[union-attr]
    assert len(history) > 1, "the session had no correction that moved θ̂"
    np.testing.assert_array_equal(np.array(history), np.array(online.theta))


def test_an_interaction_sample_is_cleaned_as_the_study_robot_cleaned_it() -> None:
    from phri_data.learners.observations import clean_torque, interaction_sample
    from phri_data.robot.description import INTERACTION_THRESHOLD_NM

    # pid_trajopt.py (CoRL 2017): 8 N·m on joints 1-3, 2 N·m on joint 4, 1 N·m on joints 5-7
    np.testing.assert_array_equal(INTERACTION_THRESHOLD_NM, [8, 8, 8, 2, 1, 1, 1])
    tau = np.array([7.9, -8.5, 3.0, 2.5, -1.0, 0.5, 1.2])
    np.testing.assert_array_equal(clean_torque(tau), [0, -8.5, 0, 2.5, 0, 0, 1.2])
    block = np.tile(tau, (100, 1))
    obs = interaction_sample(0.1, np.zeros(7), np.zeros(7), np.zeros(3), block, np.zeros((100, 6)))
    assert obs.interacting
    np.testing.assert_allclose(obs.tau_human_Nm, clean_torque(tau), rtol=1e-12)
    quiet = interaction_sample(
        0.1, np.zeros(7), np.zeros(7), np.zeros(3), np.full((100, 7), 0.9), np.zeros((100, 6))
    )
    assert not quiet.interacting and not quiet.tau_human_Nm.any()
