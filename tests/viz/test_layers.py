"""Geometry behind the viewer layers (2σ ellipsoids, the growing executed path) and the choice
of the force panel (‖F_H‖ or ‖τ_H‖)."""

from __future__ import annotations

import dataclasses

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.transform import Rotation

from phri_data.viz.layers import (
    EXECUTED_PATH_PERIOD_NS,
    ellipsoids_2sigma,
    executed_path,
    force_source,
)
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


def streams_of(t_ns: np.ndarray, pos: np.ndarray) -> SessionStreams:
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
    path = executed_path(streams_of(t, pos))
    assert path.t_ns[0] == EXECUTED_PATH_PERIOD_NS and path.t_ns[-1] == t[-1]
    lengths = [len(p) for p in path.paths]
    assert lengths == sorted(lengths) and lengths[-1] <= 251
    for row_t, strip in zip(path.t_ns, path.paths, strict=True):
        assert strip[:, 0].max() <= row_t / 1e9 + 1e-12
    np.testing.assert_allclose(path.paths[-1][-1], pos[-1])


def _with(
    wrench: np.ndarray | None, tau: np.ndarray | None, source: str = "iact-corl2017"
) -> SessionStreams:
    n = 10
    t = np.arange(n, dtype=np.int64) * 1_000_000
    base = streams_of(t, np.zeros((n, 3)))
    changes: dict[str, object] = {"facts": {"source": source}}
    if wrench is not None:
        changes |= {"wrench_t_ns": t, "wrench_ee_N": np.broadcast_to(wrench, (n, 6)).copy()}
    if tau is not None:
        changes |= {"tau_human_t_ns": t, "tau_human_Nm": np.broadcast_to(tau, (n, 7)).copy()}
    return dataclasses.replace(base, **changes)


def test_force_panel_shows_joint_torques_only_without_a_wrench() -> None:
    push = np.array([3.0, 0, 0, 0, 0, 0])
    tau = np.full(7, 0.5)
    assert force_source(_with(push, tau)) == "wrench"  # simulated: both streams
    assert force_source(_with(push, None)) == "wrench"
    assert force_source(_with(np.zeros(6), tau)) == "joint_torque"  # imported: wrench zeros
    assert force_source(_with(None, tau)) == "joint_torque"  # no wrench topic at all
    assert force_source(_with(np.zeros(6), np.zeros(7))) == "wrench"  # nothing pushed at all
    assert force_source(_with(np.full(6, np.nan), tau)) == "joint_torque"
    # a simulated session before its first push: zero wrench, noisy τ_H, still the wrench
    assert force_source(_with(np.zeros(6), tau, "simulation")) == "wrench"
    assert force_source(_with(None, tau, "simulation")) == "wrench"
