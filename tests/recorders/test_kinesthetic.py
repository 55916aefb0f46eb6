"""Kinesthetic demonstrations: the guided path, the executed record, hands off while guiding."""

from __future__ import annotations

import numpy as np

from phri_data.recorders.config import RecordConfig, SessionConfig
from phri_data.recorders.kinesthetic import KinestheticDemonstration
from phri_data.recorders.session import run_session
from phri_data.recorders.setup import build_session
from phri_data.schema.feedback import DemonstrationRecord
from tests.recorders.test_protocol import ListeningLearner


def _config(protocol: str, arm: str = "impedance") -> SessionConfig:
    record = RecordConfig(task="cup", learner="none", human="rational", protocol=protocol, arm=arm)
    return record.session_configs()[0]


def test_the_guided_path_is_a_deformation_of_the_optimal_segment() -> None:
    setup = build_session(_config("corrections+demonstration:5"))
    demo = KinestheticDemonstration(setup, 5.0)
    optimal = setup.optimal
    t = demo.guided.t_s
    np.testing.assert_allclose(t, np.arange(11) * 0.5)
    xi, xi_star = demo.guided.waypoints_rad, optimal.waypoints_rad[:11]
    np.testing.assert_allclose(xi[[0, -1]], xi_star[[0, -1]], atol=1e-12)  # ends fixed
    amplitude = 5.0 * setup.teacher.params.demo_deform_rad  # 5σ of one joint's offset
    assert np.abs(xi - xi_star).max() < amplitude
    assert demo.active(4.9) and not demo.active(5.0)


def test_a_demonstration_session_records_the_executed_segment() -> None:
    config = _config("corrections+demonstration:5")
    learner = ListeningLearner()
    run = run_session(config, None, learner=learner)
    records = [r for r in run.feedback if isinstance(r, DemonstrationRecord)]
    assert len(records) == 1 == len(run.feedback) and learner.heard == records
    rec = records[0]
    assert (rec.t_start_ns, rec.t_end_ns) == (0, 5_000_000_000)
    np.testing.assert_array_equal(rec.waypoint_t_ns, np.arange(11) * 500_000_000)
    guided = KinestheticDemonstration(build_session(config), 5.0).guided  # the same draws
    # the stiff impedance arm tracks the guided path within millimetre-radians (≈ 5e-3 rad)
    assert np.abs(rec.waypoints_rad - guided.waypoints_rad).max() < 0.03
    assert rec.ee_path_world_m.shape == (11, 3) and rec.phi.shape == (2,)
    steps = run.steps[0]
    guiding = steps.t_ns < 5_000_000_000
    assert not np.any(steps.wrench_ee_N[guiding])  # the human model does not push meanwhile


def test_demonstrations_are_reproducible_and_near_optimal() -> None:
    a = run_session(_config("demonstration", arm=""), None)
    b = run_session(_config("demonstration", arm=""), None)
    rec_a, rec_b = a.feedback[0], b.feedback[0]
    assert isinstance(rec_a, DemonstrationRecord) and isinstance(rec_b, DemonstrationRecord)
    np.testing.assert_array_equal(rec_a.waypoints_rad, rec_b.waypoints_rad)
    assert rec_a.t_end_ns == 15_000_000_000  # the whole task
    theta_star = np.asarray(a.setup.task.theta_star)
    theta0_plan = a.setup.context.plan(np.asarray(a.setup.task.theta0), None, 0.0)
    # far cheaper for the person than the θ0 plan (≈ 4 against ≈ 22 cost units)
    assert theta_star @ rec_a.phi < 0.5 * theta_star @ a.setup.context.features(
        theta0_plan.waypoints_rad
    )
