"""The study arm against the study's own logs: the shipped `jaco-admittance` constants are the fit
to the CoRL 2017 condition-A logs, and in MuJoCo they follow the logged joint angles far closer
than the joint impedance does."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from phri_data.calibration.arm import fit_arm_response, planned_joint_path, replay_arm
from phri_data.errors import ConfigError
from phri_data.importers.base import StudySession
from phri_data.importers.iact_corl2017 import IactCorl2017
from phri_data.robot import arms
from phri_data.robot.arms import ImpedanceGains, arm_gains, jaco_admittance_gains

FITTED_JOINTS = (1, 3, 4, 5, 6)
"""Joints (0-based) with enough interaction samples; joints 0 and 2 take joint 1's value."""


@pytest.fixture(scope="module")
def condition_a(shared_datasets: Path) -> list[StudySession]:
    """The 60 CoRL 2017 condition-A sessions of cup, table and laptop (plan in force known)."""
    folder = shared_datasets / "iact_corl2017"
    importer = IactCorl2017()
    found = importer.find_sessions(folder)
    sessions = [
        importer.read_session(folder, e)
        for e in found.sessions
        if e.key is not None and e.key.method == "A" and e.key.task in (1, 2, 3)
    ]
    assert len(sessions) == 60
    return sessions


def test_shipped_arm_is_the_fit_to_the_logs(condition_a: list[StudySession]) -> None:
    fit = fit_arm_response(condition_a)
    assert fit.position_gain_1_s == pytest.approx(arms.JACO_POSITION_GAIN_1_S, abs=5e-4)
    assert fit.velocity_feedforward == pytest.approx(arms.JACO_VELOCITY_FEEDFORWARD, abs=5e-4)
    for j in FITTED_JOINTS:
        shipped = arms.JACO_ADMITTANCE_RAD_S_PER_NM[j]
        assert fit.admittance_rad_s_per_Nm[j] == pytest.approx(shipped, rel=5e-3)
    for j in (0, 2):
        assert fit.admittance_rad_s_per_Nm[j] is None
        assert arms.JACO_ADMITTANCE_RAD_S_PER_NM[j] == arms.JACO_ADMITTANCE_RAD_S_PER_NM[1]
    # the linear model explains most of the free motion; a push moves the wrist joints
    # several times faster per N·m than the shoulder
    assert fit.free_r2 > 0.75
    a = fit.admittance_rad_s_per_Nm
    assert a[4] is not None and a[1] is not None and a[4] > 4 * a[1]


def test_study_arm_follows_the_logged_angles_better_than_the_impedance(
    condition_a: list[StudySession],
) -> None:
    sessions = condition_a[::3]  # 20 sessions, every task
    study = np.mean([replay_arm(s, jaco_admittance_gains()) for s in sessions])
    impedance = np.mean([replay_arm(s, ImpedanceGains()) for s in sessions])
    # measured on all 60: 0.047 rad against 0.129 rad
    assert study < 0.075
    assert study < 0.6 * impedance


def test_planned_path_is_the_upsampled_plan(condition_a: list[StudySession]) -> None:
    session = condition_a[0]
    coarse = session.plans[0].waypoints_study_rad
    q, qd = planned_joint_path(session, np.array([0.0, 5.0, 15.0, 20.0]))
    np.testing.assert_allclose(q[:3], coarse[[0, 1, 3]], atol=1e-12)
    np.testing.assert_allclose(q[3], coarse[-1], atol=1e-12)
    np.testing.assert_allclose(qd[3], 0.0)
    np.testing.assert_allclose(qd[0], (coarse[1] - coarse[0]) / 5.0, atol=1e-12)


def test_arm_gains_by_name() -> None:
    assert arm_gains("impedance") == ImpedanceGains()
    jaco = arm_gains("jaco-admittance")
    np.testing.assert_allclose(
        np.asarray(jaco.kp_Nm_per_rad) / np.asarray(jaco.kd_Nms_per_rad),
        arms.JACO_POSITION_GAIN_1_S,
    )
    with pytest.raises(Exception, match="choose one of impedance, jaco-admittance"):
        arm_gains("stiff")


def test_fit_needs_sessions() -> None:
    with pytest.raises(ConfigError, match="no sessions"):
        fit_arm_response([])
