"""Geometry behind the viewer layers: 2σ ellipsoids and the growing executed path."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from phri_data.viz.layers import EXECUTED_PATH_PERIOD_NS, ellipsoids_2sigma, executed_path
from phri_data.viz.streams import SessionStreams, TimedPaths


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(1e-6, 1.0), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(lambda q: np.linalg.norm(q) > 0.1),
)
def test_ellipsoid_axes_are_2_sigma_along_the_principal_axes(
    sigmas: list[float], quat: list[float]
) -> None:
    rot = Rotation.from_quat(quat).as_matrix()
    cov = rot @ np.diag(np.square(sigmas)) @ rot.T
    half, q = ellipsoids_2sigma(cov[None])
    axes = Rotation.from_quat(q[0]).as_matrix()
    rebuilt = axes @ np.diag(np.square(half[0] / 2)) @ axes.T
    np.testing.assert_allclose(rebuilt, cov, atol=1e-9)
    np.testing.assert_allclose(
        np.sort(half[0]), np.sort(2 * np.asarray(sigmas)), rtol=1e-6, atol=1e-7
    )


def _streams(t_ns: np.ndarray, pos: np.ndarray) -> SessionStreams:
    empty_t, empty = np.zeros(0, np.int64), np.zeros((0, 3))
    return SessionStreams(
        facts={},
        ee_t_ns=t_ns,
        ee_pos_world_m=pos,
        wrench_t_ns=empty_t,
        wrench_ee_N=np.zeros((0, 6)),
        tau_human_t_ns=empty_t,
        tau_human_Nm=np.zeros((0, 7)),
        hand_measured_t_ns=empty_t,
        hand_measured_world_m=empty,
        hand_predicted_t_ns=empty_t,
        hand_predicted_world_m=empty,
        hand_cov_world_m2=np.zeros((0, 3, 3)),
        hand_horizon=TimedPaths(empty_t, []),
        plans={},
        theta_t_ns=empty_t,
        theta=np.zeros((0, 0)),
    )


def test_executed_path_grows_and_never_shows_the_future() -> None:
    t = np.arange(2500, dtype=np.int64) * 1_000_000  # 2.5 s at 1 kHz
    pos = np.stack([t / 1e9, np.zeros_like(t, float), np.ones_like(t, float)], axis=1)
    path = executed_path(_streams(t, pos))
    assert path.t_ns[0] == EXECUTED_PATH_PERIOD_NS and path.t_ns[-1] == t[-1]
    lengths = [len(p) for p in path.paths]
    assert lengths == sorted(lengths) and lengths[-1] <= 251
    for row_t, strip in zip(path.t_ns, path.paths, strict=True):
        assert strip[:, 0].max() <= row_t / 1e9 + 1e-12
    np.testing.assert_allclose(path.paths[-1][-1], pos[-1])
