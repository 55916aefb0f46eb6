"""`phri record --arm`: the studies' Jaco by default on the study tasks, stored with the session,
and a push moves it as the fitted admittance says."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import run_cli

from phri_data.datasets.reader import parse_session_config
from phri_data.recorders.config import RecordConfig, SessionConfig
from phri_data.robot import arms
from phri_data.robot.arms import ImpedanceGains, jaco_admittance_gains
from phri_data.robot.world import PHYSICS_DT_S, ArmWorld
from phri_data.tasks import TASKS


def _arms(out: Path) -> list[str]:
    rows = pq.read_table(out / "tables" / "sessions.parquet").to_pylist()
    return [json.loads(r["config_json"])["arm"] for r in rows]


def test_study_tasks_default_to_the_jaco_and_the_arm_is_stored(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    base = ["record", "--task", "cup", "--learner", "none", "--duration", "2", "--quiet"]
    for arm, expected in (("", "jaco-admittance"), ("impedance", "impedance")):
        out = tmp_path / (arm or "default")
        extra = ["--arm", arm] if arm else []
        result = run_cli(capsys, *base, *extra, "--out", str(out))
        assert result.code == 0, result.err
        assert _arms(out) == [expected]
    q = {
        name: pq.read_table(tmp_path / name / "tables" / "steps").column("q_rad")
        for name in ("default", "impedance")
    }
    assert q["default"].to_pylist() != q["impedance"].to_pylist()


def test_other_tasks_default_to_the_impedance() -> None:
    config = RecordConfig(task="transport", learner="none", human="rational")
    assert config.session_configs()[0].arm == "impedance"
    assert RecordConfig(task="hri-table", learner="map", human="rational").session_configs()[
        0
    ].arm == ("jaco-admittance")


def test_bad_arm_is_one_line_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ds"
    result = run_cli(
        capsys, "record", "--task", "cup", "--arm", "stiff", "--out", str(out), "--quiet"
    )
    assert result.code == 2
    assert "--arm 'stiff'" in result.err and "jaco-admittance" in result.err
    assert len(result.err.strip().splitlines()) == 1
    assert not out.exists()


def test_a_config_without_arm_is_an_impedance_session() -> None:
    """Sessions recorded before format 1.4.0 have no arm key: they ran on the impedance."""
    config = SessionConfig("s", 0, "cup", "map", "rational", 0)
    old = config.to_dict()
    del old["arm"]
    parsed = parse_session_config(json.dumps(old), "sessions.parquet", "s")
    assert parsed.arm == "impedance" and parsed == config


def _pushed(gains: ImpedanceGains, joint: int, torque_Nm: float, seconds: float) -> np.ndarray:
    """Joint angles (7,) after holding the start pose while `torque_Nm` acts on `joint`."""
    arm = ArmWorld(gains=gains)
    q0 = np.asarray(TASKS.get("cup").start_q_rad)
    arm.reset(q0)
    arm.data.qfrc_applied[arm.qvel_adr[joint]] = torque_Nm
    for _ in range(round(seconds / PHYSICS_DT_S)):
        mujoco.mj_step(arm.model, arm.data)
    return np.asarray(arm.data.qpos[arm.qpos_adr]) - q0


@pytest.mark.parametrize("joint", [1, 4])
def test_a_push_moves_the_jaco_at_its_admittance(joint: int) -> None:
    torque = 1.0
    a, k_e = arms.JACO_ADMITTANCE_RAD_S_PER_NM[joint], arms.JACO_POSITION_GAIN_1_S
    for seconds in (0.2, 2.0):
        moved = _pushed(jaco_admittance_gains(), joint, torque, seconds)[joint]
        # first order: x(t) = a τ (1 − e^(−k_e t)) / k_e, after a few ms of inertia
        expected = a * torque * (1 - np.exp(-k_e * seconds)) / k_e
        assert moved == pytest.approx(expected, rel=0.1)
    # a held push moves the Jaco further than the impedance's τ/kp (the drift back is slow)
    stiff = _pushed(ImpedanceGains(), joint, torque, 2.0)[joint]
    assert stiff == pytest.approx(torque / ImpedanceGains().kp_Nm_per_rad[joint], rel=0.1)
    assert moved > 1.5 * stiff
