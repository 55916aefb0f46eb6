"""Per-session behaviour: hand-made cases and real CoRL 2017 sessions."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from phri_data.calibration.behaviour import (
    METRIC_NAMES,
    behaviour,
    max_distance_to_path,
    path_length,
)
from phri_data.calibration.sessions import SimulationJob, real_sessions, resample_path, simulate
from phri_data.datasets.reader import open_dataset
from phri_data.errors import ConfigError


def _line(n: int) -> np.ndarray:
    return np.stack([np.linspace(0.0, 1.0, n), np.zeros(n), np.zeros(n)], axis=1)


def test_behaviour_of_a_hand_made_session() -> None:
    tau = np.zeros((3, 7))
    tau[:, 1] = [9.0, -12.0, 10.0]
    tau[1, 6] = 1.5
    executed = np.array([[0, 0, 0], [0.5, 0.2, 0], [1, 0, 0]], dtype=float)
    m = behaviour(
        effort_l2_Nm=31.0,
        interaction_time_s=0.3,
        corrections_s=[(2.0, 2.2), (5.0, 5.1)],
        interaction_tau_Nm=tau,
        ee_executed_world_m=executed,
        ee_planned_world_m=_line(2),
    )
    assert set(m) == set(METRIC_NAMES)
    assert m["n_corrections"] == 2 and m["correction_s"] == pytest.approx(0.15)
    assert m["first_onset_s"] == 2.0 and m["mean_onset_s"] == 3.5
    assert m["peak_tau_j2_Nm"] == 12.0 and m["peak_tau_j7_Nm"] == 1.5 and m["peak_tau_j1_Nm"] == 0
    assert m["path_ratio"] == pytest.approx(2 * math.hypot(0.5, 0.2))
    assert m["max_deviation_m"] == pytest.approx(0.2)


def test_a_session_without_corrections_has_no_onsets() -> None:
    m = behaviour(
        effort_l2_Nm=0.0,
        interaction_time_s=0.0,
        corrections_s=[],
        interaction_tau_Nm=np.zeros((0, 7)),
        ee_executed_world_m=_line(5),
        ee_planned_world_m=_line(3),
    )
    assert math.isnan(m["first_onset_s"]) and math.isnan(m["mean_onset_s"])
    assert m["n_corrections"] == 0 and m["correction_s"] == 0
    assert m["path_ratio"] == pytest.approx(1.0) and m["max_deviation_m"] == pytest.approx(0.0)


def test_path_helpers() -> None:
    assert path_length(_line(11)) == pytest.approx(1.0)
    # a point beside the middle of a segment, one past its end
    pts = np.array([[0.5, 0.3, 0.0], [1.4, 0.0, 0.0]])
    assert max_distance_to_path(pts, _line(2)) == pytest.approx(0.4)
    grid = resample_path(np.array([0.0, 1.0]), np.array([[0, 0, 0], [1, 0, 0]], dtype=float))
    assert grid.shape == (11, 3) and grid[5, 0] == pytest.approx(0.5)


def test_real_sessions_follow_the_logs(corl_small: Path) -> None:
    ds = open_dataset(corl_small)
    real = real_sessions(ds, condition="A")
    assert len(real) == 12 and {s.task for s in real} == {"cup", "table"}
    assert all(s.condition == "A" and s.participant.startswith("corl2017-p0") for s in real)
    rows = {e.session_id: e.row for e in ds if e.row is not None}
    for s in real:
        row = rows[s.session_id]
        assert s.metrics["effort_l2_Nm"] == row["effort_l2_Nm"]
        assert s.metrics["n_corrections"] == row["n_corrections"]
        assert 0.9 < s.metrics["path_ratio"] < 2.0  # the study robot's executed vs planned path
    # cup corrections turn the wrist, table corrections push the shoulder/elbow down
    cup = [s.metrics for s in real if s.task == "cup"]
    table = [s.metrics for s in real if s.task == "table"]
    assert np.mean([m["peak_tau_j2_Nm"] for m in table]) > 8.0
    assert np.mean([m["peak_tau_j7_Nm"] for m in cup]) > np.mean(
        [m["peak_tau_j7_Nm"] for m in table]
    )


def test_real_sessions_refuse_a_condition_without_sessions(corl_small: Path) -> None:
    ds = open_dataset(corl_small)
    with pytest.raises(ConfigError, match=r"condition 'C'.*conditions: A, B"):
        real_sessions(ds, condition="C")
    with pytest.raises(ConfigError, match="of tasks laptop"):
        real_sessions(ds, condition="A", tasks=["laptop"])


def test_simulate_measures_what_the_session_did() -> None:
    job = SimulationJob("cup", "none", "rational", (), "corl2017", 0, 0)
    m = simulate(job)
    assert set(METRIC_NAMES) <= set(m)
    assert m["effort_l2_Nm"] > 0 and m["n_corrections"] >= 1
    assert 0.0 <= m["at_force_limit_fraction"] <= 1.0
    assert simulate(job) == m  # deterministic
