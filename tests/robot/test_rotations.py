"""The URDF and scene conversions of `phri_data.robot.rotations` give scipy's quaternions bit
for bit (the kinematics and the viewer's helper process then need no scipy)."""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from phri_data.robot.rotations import quat_from_matrix, quat_from_rpy


def test_rpy_matches_scipy_bit_for_bit() -> None:
    rng = np.random.default_rng(0)
    cases = [rng.uniform(-4.0, 4.0, 3) for _ in range(500)]
    cases += [
        np.array(v) for v in ([0, 0, 0], [-3.128119785, 0, 0], [0, np.pi, 0], [np.pi / 2, 0, 0])
    ]
    for rpy in cases:
        assert quat_from_rpy(rpy).tobytes() == Rotation.from_euler("xyz", rpy).as_quat().tobytes()


def test_matrix_matches_scipy_bit_for_bit_on_every_branch() -> None:
    rng = np.random.default_rng(1)
    mats = [Rotation.random(random_state=rng).as_matrix() for _ in range(500)]
    mats += [Rotation.from_euler("xyz", [a, b, c]).as_matrix() for a, b, c in np.eye(3) * np.pi]
    branches = set()
    for m in mats:
        branches.add(int(np.argmax([m[0, 0], m[1, 1], m[2, 2], np.trace(m)])))
        assert quat_from_matrix(m).tobytes() == Rotation.from_matrix(m).as_quat().tobytes()
    assert branches == {0, 1, 2, 3}
