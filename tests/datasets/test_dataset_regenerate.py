"""Decoding a session MCAP back into records regenerates the recorder's tables exactly."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from corpus_source import map_source

from phri_data.datasets.integrity.regenerate import (
    FINAL_STATE_COLUMNS,
    session_rows,
    steps_table_of,
)
from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.errors import DatasetError
from phri_data.store.mcapfile.decode import decode_session
from phri_data.store.tables import (
    CORRECTIONS_SCHEMA,
    PLANS_SCHEMA,
    read_steps_table,
    write_parquet,
    write_rows_table,
)


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return map_source(tmp_path_factory)


@pytest.fixture(scope="module")
def sid(source: Path) -> str:
    return str(pq.read_table(source / "tables" / "sessions.parquet")["session_id"][0])


def test_decoded_records_equal_the_recorded_ones(source: Path, sid: str) -> None:
    decoded = decode_session(source / "sessions" / f"{sid}.mcap")
    assert decoded.session_id == sid and decoded.complete
    assert decoded.metadata["task"] == "table" and decoded.config["learner"] == "map"
    _, steps = read_steps_table(source / "tables" / "steps" / f"{sid}.parquet")
    for name in ("t_ns", "q_rad", "qd_rad_s", "tau_cmd_Nm", "wrench_ee_N", "tau_human_Nm"):
        assert np.array_equal(getattr(decoded.steps, name), getattr(steps, name)), name
    assert len(decoded.thetas) > 1, "the fixture session should change θ̂"
    assert [e.kind for e in decoded.events][-1] == "session_end"


def test_regenerated_tables_are_byte_identical(source: Path, sid: str, tmp_path: Path) -> None:
    decoded = decode_session(source / "sessions" / f"{sid}.mcap")
    write_parquet(tmp_path / "steps.parquet", steps_table_of(decoded))
    original = source / "tables"
    assert (tmp_path / "steps.parquet").read_bytes() == (
        original / "steps" / f"{sid}.parquet"
    ).read_bytes()
    rows = session_rows(decoded)
    assert rows.corrections, "the fixture session should hold a correction"
    write_rows_table(tmp_path / "c.parquet", rows.corrections, CORRECTIONS_SCHEMA)
    write_rows_table(tmp_path / "p.parquet", rows.plans, PLANS_SCHEMA)
    assert (tmp_path / "c.parquet").read_bytes() == (original / "corrections.parquet").read_bytes()
    assert (tmp_path / "p.parquet").read_bytes() == (original / "plans.parquet").read_bytes()
    logged = pq.read_table(original / "sessions.parquet").to_pylist()[0]
    for key, value in logged.items():
        mine = rows.session[key]
        mine = mine.tolist() if isinstance(mine, np.ndarray) else mine
        if key in FINAL_STATE_COLUMNS:  # the final physics state is not in the MCAP
            assert math.isclose(mine, value, rel_tol=1e-4), key
        else:
            assert mine == value, key
    kept = session_rows(decoded, old_row=logged).session
    assert all(kept[c] == logged[c] for c in FINAL_STATE_COLUMNS)


def test_a_damaged_file_is_not_decoded(source: Path, sid: str, tmp_path: Path) -> None:
    data = (source / "sessions" / f"{sid}.mcap").read_bytes()
    (tmp_path / "cut.mcap").write_bytes(data[: len(data) // 2])
    with pytest.raises(DatasetError, match="damaged MCAP"):
        decode_session(tmp_path / "cut.mcap")


def test_repair_restores_a_dataset_whose_tables_were_all_lost(
    source: Path, sid: str, tmp_path: Path
) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    shutil.rmtree(ds / "tables")
    assert not verify_dataset(ds).ok
    report = repair_dataset(ds)
    assert not report.unfixed
    assert verify_dataset(ds).ok
    for rel in (
        "tables/corrections.parquet",
        "tables/plans.parquet",
        f"tables/steps/{sid}.parquet",
    ):
        assert (ds / rel).read_bytes() == (source / rel).read_bytes(), rel
