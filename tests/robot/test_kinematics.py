"""The twin's kinematics: MuJoCo vs pinocchio, and vs the study's own URDF."""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from phri_data.errors import RobotError
from phri_data.robot.arms import ImpedanceGains
from phri_data.robot.description import EE_LINK, JOINT_NAMES, study_to_urdf, urdf_to_study
from phri_data.robot.kinematics import ArmKinematics
from phri_data.robot.world import ArmWorld


@pytest.fixture(scope="module")
def kin() -> ArmKinematics:
    return ArmKinematics()


def _random_q(rng: np.random.Generator, kin: ArmKinematics, n: int) -> np.ndarray:
    lo = np.maximum(kin.lower_rad, -2 * np.pi)
    hi = np.minimum(kin.upper_rad, 2 * np.pi)
    return rng.uniform(lo, hi, size=(n, 7))


def test_mujoco_and_pinocchio_agree_to_1e9(kin: ArmKinematics) -> None:
    world = ArmWorld()
    rng = np.random.default_rng(0)
    for q in _random_q(rng, kin, 200):
        world.data.qpos[world.qpos_adr] = q
        mujoco.mj_kinematics(world.model, world.data)
        pos, rot = kin.ee_pose(q)
        assert np.abs(world.data.xpos[world.ee_body_id] - pos).max() <= 1e-9
        assert np.abs(world.data.xmat[world.ee_body_id].reshape(3, 3) - rot).max() <= 1e-9


def test_ee_matches_study_urdf_within_1mm(kin: ArmKinematics, shared_datasets: Path) -> None:
    text = (shared_datasets / "iact_corl2017" / "jaco_dynamics.urdf").read_text()
    study = pin.buildModelFromXML(text.replace('type="continuous"', 'type="revolute"'))
    data = study.createData()
    frame = study.getFrameId(EE_LINK)
    arm_idx = [study.joints[study.getJointId(n)].idx_q for n in JOINT_NAMES]
    rng = np.random.default_rng(1)
    worst = 0.0
    for q in _random_q(rng, kin, 200):
        q_study = pin.neutral(study)
        q_study[arm_idx] = q
        pin.framesForwardKinematics(study, data, q_study)
        worst = max(worst, float(np.linalg.norm(data.oMf[frame].translation - kin.ee_position(q))))
    assert worst <= 1e-3


def test_joint_quaternions_compose_to_forward_kinematics(kin: ArmKinematics) -> None:
    rng = np.random.default_rng(2)
    qs = _random_q(rng, kin, 20)
    quats = kin.joint_quaternions(qs)
    for q, per_joint in zip(qs, quats, strict=True):
        pose = np.eye(4)
        for origin, quat in zip(kin.joint_origins[:7], per_joint, strict=True):
            step = np.eye(4)
            step[:3, :3] = Rotation.from_quat(quat).as_matrix()
            step[:3, 3] = origin.xyz_m
            pose = pose @ step
        pos, rot = kin.ee_pose(q)
        np.testing.assert_allclose(pose[:3, 3], pos, atol=1e-12)
        np.testing.assert_allclose(pose[:3, :3], rot, atol=1e-12)


def test_jacobian_matches_finite_differences(kin: ArmKinematics) -> None:
    q = _random_q(np.random.default_rng(3), kin, 1)[0]
    jac = kin.jacobian(q)
    eps = 1e-6
    for j in range(7):
        dq = np.zeros(7)
        dq[j] = eps
        fd = (kin.ee_position(q + dq) - kin.ee_position(q - dq)) / (2 * eps)
        np.testing.assert_allclose(jac[:3, j], fd, atol=1e-7)


def test_study_convention_offsets_joint_3_only() -> None:
    q = np.zeros(7)
    assert np.array_equal(study_to_urdf(q) != 0, np.eye(7, dtype=bool)[2])
    np.testing.assert_allclose(urdf_to_study(study_to_urdf(q + 0.3)), q + 0.3)


def test_bad_joint_vector_and_gains_are_refused(kin: ArmKinematics) -> None:
    with pytest.raises(RobotError, match="shape"):
        kin.ee_pose(np.zeros(6))
    with pytest.raises(RobotError, match="kp_Nm_per_rad"):
        ImpedanceGains(kp_Nm_per_rad=(1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0))


def test_impedance_holds_pose_and_yields_to_a_push() -> None:
    world = ArmWorld()
    q0 = study_to_urdf(np.deg2rad([210.8, 241.0, 209.2, 97.8, 316.8, 91.9, 322.8]))
    world.reset(q0)
    for _ in range(500):
        mujoco.mj_step(world.model, world.data)
    assert np.abs(world.data.qpos[world.qpos_adr] - q0).max() < 1e-6
    start = world.ee_position()
    world.data.xfrc_applied[world.ee_body_id, 2] = 20.0
    for _ in range(1000):
        mujoco.mj_step(world.model, world.data)
    assert world.ee_position()[2] - start[2] > 0.01
