"""PreferredPath validation, PathSampler interpolation / nearest point, quaternion helpers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from phri_data.errors import HumanModelError
from phri_data.humans import PathSampler, PreferredPath
from phri_data.robot.rotations import (
    quat_normalize,
    quat_to_rotvec,
    rotation_error,
    rotvec_between,
    rotvec_to_quat,
    slerp,
)


def random_path(seed: int, k: int = 12) -> PreferredPath:
    rng = np.random.default_rng(seed)
    t = np.cumsum(rng.uniform(0.05, 0.5, size=k))
    p = np.cumsum(rng.normal(scale=0.05, size=(k, 3)), axis=0)
    q = Rotation.from_rotvec(np.cumsum(rng.normal(scale=0.3, size=(k, 3)), axis=0)).as_quat()
    return PreferredPath(t, p, q)


def test_validation() -> None:
    t, p, q = np.array([0.0, 1.0]), np.zeros((2, 3)), np.tile([0, 0, 0, 1.0], (2, 1))
    with pytest.raises(HumanModelError, match="p_world_m"):
        PreferredPath(t, p[:1], q)
    with pytest.raises(HumanModelError, match="increasing"):
        PreferredPath(np.array([1.0, 1.0]), p, q)
    with pytest.raises(HumanModelError, match="NaN"):
        PreferredPath(np.array([0.0, math.nan]), p, q)
    with pytest.raises(HumanModelError, match="zero quaternion"):
        PreferredPath(t, p, np.zeros((2, 4)))
    with pytest.raises(HumanModelError, match="empty"):
        PreferredPath(np.zeros(0), np.zeros((0, 3)), np.zeros((0, 4)))
    path = PreferredPath(t, p, 2.0 * q)
    np.testing.assert_allclose(np.linalg.norm(path.quat_world_xyzw, axis=1), 1.0)
    with pytest.raises(ValueError, match="read-only"):
        path.t_s[0] = 3.0


def test_interpolation_exact_at_samples_and_held_outside() -> None:
    path = random_path(0)
    s = PathSampler(path)
    p, q = s.pose(path.t_s)
    np.testing.assert_allclose(p, path.p_world_m, atol=1e-12)
    np.testing.assert_allclose(np.abs(np.sum(q * path.quat_world_xyzw, axis=1)), 1.0, atol=1e-12)
    p_out, _ = s.pose(np.array([path.t_s[0] - 5.0, path.t_s[-1] + 5.0]))
    np.testing.assert_allclose(p_out[0], path.p_world_m[0])
    np.testing.assert_allclose(p_out[1], path.p_world_m[-1])
    v, w = s.velocity(np.array([path.t_s[0] - 1.0, path.t_s[-1] + 1.0]))
    assert not v.any() and not w.any()


def test_slerp_matches_scipy_and_velocity() -> None:
    path = random_path(1)
    s = PathSampler(path)
    t = np.linspace(path.t_s[0], path.t_s[-1] - 1e-9, 500)
    _, q = s.pose(t)
    idx = np.searchsorted(path.t_s, t, side="right") - 1
    u = (t - path.t_s[idx]) / (path.t_s[idx + 1] - path.t_s[idx])
    ref = slerp(path.quat_world_xyzw[idx], path.quat_world_xyzw[idx + 1], u)
    assert np.abs(np.abs(np.sum(q * ref, axis=1)) - 1.0).max() < 1e-12
    # angular velocity = rotvec of one segment / its duration, consistent with the poses
    _, w = s.velocity(t[:1])
    dt = 1e-6
    _, q2 = s.pose(t[:1] + dt)
    w_fd = rotation_error(q2, q[:1]) / dt
    np.testing.assert_allclose(w, w_fd, atol=1e-4)


def test_constant_path() -> None:
    path = PreferredPath.constant(np.array([0.1, 0.2, 0.3]), np.array([0, 0, 0, 1.0]))
    s = PathSampler(path)
    p, _ = s.pose(np.array([-1.0, 0.0, 7.0]))
    np.testing.assert_allclose(p, np.tile([0.1, 0.2, 0.3], (3, 1)))
    v, w = s.velocity(np.array([0.5]))
    assert not v.any() and not w.any()
    np.testing.assert_allclose(s.nearest_time(np.zeros((2, 3)), -1.0, 1.0), 0.0)


@settings(max_examples=30, deadline=None)
@given(st.integers(0, 10_000))
def test_nearest_time_matches_brute_force(seed: int) -> None:
    path = random_path(seed, k=8)
    s = PathSampler(path)
    rng = np.random.default_rng(seed)
    pts = path.p_world_m.mean(axis=0) + rng.normal(scale=0.1, size=(20, 3))
    got = s.nearest_time(pts, path.t_s[0] - 1, path.t_s[-1] + 1)
    fine = np.linspace(path.t_s[0], path.t_s[-1], 20001)
    fp = s.pose(fine)[0]
    d = np.linalg.norm(pts[:, None] - fp[None], axis=2)
    best = d.min(axis=1)
    got_d = np.linalg.norm(s.pose(got)[0] - pts, axis=1)
    assert np.all(got_d <= best + 1e-6)


def test_quaternion_helpers_match_scipy() -> None:
    rng = np.random.default_rng(0)
    a, b = quat_normalize(rng.normal(size=(200, 4))), quat_normalize(rng.normal(size=(200, 4)))
    ref = (Rotation.from_quat(a) * Rotation.from_quat(b).inv()).as_rotvec()
    np.testing.assert_allclose(rotation_error(a, b), ref, atol=1e-12)
    np.testing.assert_allclose(rotvec_between(a, b), ref, atol=1e-12)
    np.testing.assert_allclose(rotvec_between(a, a), 0.0, atol=1e-12)
    r = rng.normal(scale=1.0, size=(50, 3))
    np.testing.assert_allclose(
        quat_to_rotvec(rotvec_to_quat(r)), Rotation.from_rotvec(r).as_rotvec()
    )
    tiny = np.array([[1e-10, 0.0, 0.0]])
    np.testing.assert_allclose(quat_to_rotvec(rotvec_to_quat(tiny)), tiny, rtol=1e-6)


def test_quaternion_sign_flips_do_not_take_the_long_way() -> None:
    t = np.linspace(0.0, 1.0, 11)
    rv = np.stack([0 * t, 0 * t, 0.1 * t], axis=1)
    q = Rotation.from_rotvec(rv).as_quat()
    q[1::2] *= -1.0  # same rotations, alternating signs
    s = PathSampler(PreferredPath(t, np.zeros((11, 3)), q))
    _, qi = s.pose(np.linspace(0.0, 1.0, 101))
    yaw = Rotation.from_quat(qi).as_rotvec()[:, 2]
    np.testing.assert_allclose(yaw, 0.1 * np.linspace(0.0, 1.0, 101), atol=1e-12)
    _, w = s.velocity(np.array([0.55]))
    np.testing.assert_allclose(w[0], [0.0, 0.0, 0.1], atol=1e-9)
