"""The session loop's batched paths equal the per-sample definitions they replace, to the bit:
the plan reference evaluated in windows, the EE streams derived once per block, the sensor
noise drawn for the whole session; the files' checksums taken as they are written."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from phri_data.errors import PlanningError
from phri_data.faults import Faults
from phri_data.planning.interpolation import SampledReference, WaypointInterpolator
from phri_data.recorders.config import RecordConfig
from phri_data.recorders.outcome import record_session
from phri_data.recorders.session import _angular_velocity, _EeRows, run_session
from phri_data.store.tables import read_steps_table

DT = 0.001


def _interpolator(seed: int = 0) -> WaypointInterpolator:
    rng = np.random.default_rng(seed)
    wp = np.cumsum(rng.normal(0.0, 0.2, size=(9, 7)), axis=0)
    return WaypointInterpolator(wp, 0.3 + 0.5 * np.arange(9))  # ends at 4.3 s


@pytest.mark.parametrize("block", [100, 37])
def test_windowed_reference_equals_direct_evaluation_at_every_sample(block: int) -> None:
    spline, n = _interpolator(), 5000  # 5 s: before the first waypoint, inside, held goal
    ref = SampledReference(spline, DT, n, first=block, largest=1000)
    q_all, qd_all = np.empty((n, 7)), np.empty((n, 7))
    for k0 in range(0, n, block):
        k1 = min(n, k0 + block)
        q_all[k0:k1], qd_all[k0:k1] = ref.rows(k0, k1)
    q, qd = spline(np.arange(n, dtype=np.int64).astype(np.float64) * DT)
    assert q.view(np.int64).tolist() == q_all.view(np.int64).tolist()
    assert qd.view(np.int64).tolist() == qd_all.view(np.int64).tolist()


def test_a_new_plan_mid_window_starts_a_new_window_at_its_block() -> None:
    a, b, n = _interpolator(0), _interpolator(1), 3000
    ref_a = SampledReference(a, DT, n)
    ref_a.rows(0, 100)
    ref_a.rows(100, 200)  # window [100, 300) of plan a
    ref_b = SampledReference(b, DT, n)  # the loop builds one per plan, at the switch
    q, qd = ref_b.rows(200, 300)
    want = b(np.arange(200, 300, dtype=np.int64).astype(np.float64) * DT)
    np.testing.assert_array_equal(q, want[0])
    np.testing.assert_array_equal(qd, want[1])
    with pytest.raises(PlanningError, match="rows"):
        ref_b.rows(2900, 3100)


def _reference_angular_velocity(q0: np.ndarray, q1: np.ndarray, dt: float) -> np.ndarray:
    """The component-wise formula the loop has always used."""
    x0, y0, z0, w0 = -q0[:, 0], -q0[:, 1], -q0[:, 2], q0[:, 3]
    x1, y1, z1, w1 = q1[:, 0], q1[:, 1], q1[:, 2], q1[:, 3]
    vx = w1 * x0 + x1 * w0 + y1 * z0 - z1 * y0
    vy = w1 * y0 - x1 * z0 + y1 * w0 + z1 * x0
    vz = w1 * z0 + x1 * y0 - y1 * x0 + z1 * w0
    w = w1 * w0 - x1 * x0 - y1 * y0 - z1 * z0
    sign = np.where(w < 0, -1.0, 1.0)
    out: np.ndarray = 2.0 * sign[:, None] * np.stack([vx, vy, vz], axis=1) / dt
    return out


def _unit_quaternions(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def test_angular_velocity_is_the_component_formula_to_the_bit() -> None:
    rng = np.random.default_rng(3)
    q0 = _unit_quaternions(rng, 4000)
    q0[::5, 2] = 0.0
    q1 = q0 + 1e-3 * rng.normal(size=q0.shape)
    q1[::7] *= -1.0  # the long way round
    for a, b in ((q0, q1), (q0, q0), (q1, q0)):
        got, want = _angular_velocity(a, b, DT), _reference_angular_velocity(a, b, DT)
        assert got.view(np.int64).tolist() == want.view(np.int64).tolist()


def test_delayed_ee_rows_equal_direct_indexing() -> None:
    rng = np.random.default_rng(4)
    n, block, delay = 1000, 100, 268
    sens = np.zeros((n + 1, 7))
    sens[:, :3] = np.cumsum(rng.normal(0.0, 1e-4, size=(n + 1, 3)), axis=0)
    sens[:, 3:] = _unit_quaternions(rng, n + 1)[:, [3, 0, 1, 2]]  # wxyz, as MuJoCo's sensor
    ee = _EeRows(sens)
    for k0 in range(0, n, block):
        k1 = k0 + block
        pos, quat, vel, angvel = ee.delayed(k0, k1, delay)
        rows = np.maximum(np.arange(k0, k1) - delay, 0)
        prev = np.maximum(rows - 1, 0)
        xyzw = sens[:, [4, 5, 6, 3]]
        np.testing.assert_array_equal(pos, sens[rows, :3])
        np.testing.assert_array_equal(quat, xyzw[rows])
        np.testing.assert_array_equal(vel, (sens[rows, :3] - sens[prev, :3]) / DT)
        want = _reference_angular_velocity(xyzw[prev], xyzw[rows], DT)
        assert angvel.view(np.int64).tolist() == want.view(np.int64).tolist()
        ee.simulated(k1)  # this block's rows are simulated after its human wrench


def test_sensor_noise_of_the_session_equals_block_by_block_draws() -> None:
    whole = np.random.default_rng(7).normal(0.0, 0.3, size=(1000, 7))
    rng = np.random.default_rng(7)
    blocks = np.concatenate([rng.normal(0.0, 0.3, size=(100, 7)) for _ in range(10)])
    np.testing.assert_array_equal(whole, blocks)


def test_recorded_files_match_their_hashes_and_the_run(tmp_path: Path) -> None:
    """The MCAP's sha256 is taken as its thread writes it, the steps table's from its bytes in
    memory: both equal the files' own; the table holds the run's samples exactly."""
    cfg = RecordConfig(task="cup", learner="none", human="rational", duration_s=2.0)
    config = cfg.session_configs()[0]
    (tmp_path / "sessions").mkdir()
    outcome, _ = record_session(config, tmp_path)
    assert not outcome.error and len(outcome.files) == 2
    for rel, digest in outcome.files.items():
        assert hashlib.sha256((tmp_path / rel).read_bytes()).hexdigest() == digest, rel
    steps_path = tmp_path / "tables" / "steps" / f"{config.session_id}.parquet"
    encodings = pq.ParquetFile(steps_path).metadata.row_group(0).column(2).encodings
    assert "BYTE_STREAM_SPLIT" in encodings  # q_rad
    _, steps = read_steps_table(steps_path)
    run = run_session(config, None)
    for name in ("t_ns", "q_rad", "tau_cmd_Nm", "ee_quat_world_xyzw", "tau_human_Nm"):
        np.testing.assert_array_equal(getattr(steps, name), getattr(run.steps[0], name))
    assert len(steps) == 2000


def test_steps_table_is_written_only_after_the_mcap_is_closed(tmp_path: Path) -> None:
    """The steps table is encoded beside the MCAP's close but reaches the disk after it: the
    stages run every mcap-chunk, mcap-closed, then the table's tmp-written, before-rename and
    after-rename, and the files are complete and hashed."""
    cfg = RecordConfig(task="cup", learner="none", human="rational", duration_s=3.0)
    config = cfg.session_configs()[0]
    (tmp_path / "ds" / "sessions").mkdir(parents=True)
    log = tmp_path / "stages.log"
    outcome, _ = record_session(config, tmp_path / "ds", Faults(log=log))
    assert not outcome.error
    stages = [line.split(" ", 1) for line in log.read_text().splitlines()]
    names = [s for s, _ in stages]
    closed = names.index("mcap-closed")
    assert set(names[:closed]) == {"mcap-chunk"} and names.count("mcap-chunk") >= 3
    assert names[closed + 1 :] == ["tmp-written", "before-rename", "after-rename"]
    assert all(p.endswith(".parquet") for _, p in stages[closed + 1 :])
    for rel, digest in outcome.files.items():
        assert hashlib.sha256((tmp_path / "ds" / rel).read_bytes()).hexdigest() == digest
