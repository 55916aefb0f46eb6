"""Parquet tables: exact round trip through pyarrow, DuckDB and our readers; atomic and
deterministic writes; errors name the file."""

from __future__ import annotations

from pathlib import Path

import duckdb
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from phri_data.errors import DatasetError, SchemaError
from phri_data.schema.records import CorrectionRecord, EventRecord, PlanRecord, StepBlock
from phri_data.store import tables

STEP_FIELDS = (
    "q_rad",
    "qd_rad_s",
    "tau_cmd_Nm",
    "ee_pos_world_m",
    "ee_quat_world_xyzw",
    "wrench_ee_N",
    "tau_human_Nm",
)


def blocks(rng: np.random.Generator, sizes: tuple[int, ...] = (1000, 1000, 337)) -> list[StepBlock]:
    out, t0 = [], 0
    for n in sizes:
        width = {"ee_pos_world_m": 3, "ee_quat_world_xyzw": 4, "wrench_ee_N": 6}
        arrays = {f: rng.normal(size=(n, width.get(f, 7))) for f in STEP_FIELDS}
        out.append(StepBlock(t_ns=(t0 + np.arange(n, dtype=np.int64)) * 1_000_000, **arrays))
        t0 += n
    return out


def joined(bs: list[StepBlock], name: str) -> np.ndarray:
    return np.concatenate([getattr(b, name) for b in bs])


@pytest.fixture
def steps(tmp_path: Path) -> tuple[Path, list[StepBlock]]:
    bs = blocks(np.random.default_rng(0))
    path = tables.steps_table_path(tmp_path, "sess-01")
    path.parent.mkdir(parents=True)
    tables.write_steps_table(path, "sess-01", bs)
    return path, bs


def test_steps_table_layout_and_pyarrow_round_trip(steps: tuple[Path, list[StepBlock]]) -> None:
    path, bs = steps
    assert path.as_posix().endswith("tables/steps/sess-01.parquet")
    meta = pq.ParquetFile(path).metadata
    assert meta.num_rows == 2337
    assert {meta.row_group(0).column(i).compression for i in range(meta.num_columns)} == {"ZSTD"}
    table = pq.read_table(path)
    assert table.schema.equals(tables.STEPS_SCHEMA)  # fixed_size_list<double>[k], int64 t_ns
    assert table.schema.field("q_rad").type == pa.list_(pa.float64(), 7)
    assert table.schema.field("wrench_ee_N").type == pa.list_(pa.float64(), 6)
    assert not (table.schema.metadata or {}).get(b"pandas")
    assert table.column("session_id").to_pylist() == ["sess-01"] * 2337
    assert np.array_equal(table.column("t_ns").to_numpy(), joined(bs, "t_ns"))
    for name in STEP_FIELDS:
        col = table.column(name).combine_chunks()
        got = col.flatten().to_numpy().reshape(len(col), -1)
        assert np.array_equal(got, joined(bs, name)), name
    sid, back = tables.read_steps_table(path)
    assert sid == "sess-01"
    for name in ("t_ns", *STEP_FIELDS):
        assert np.array_equal(getattr(back, name), joined(bs, name)), name
    assert back.t_ns.dtype == np.int64 and back.q_rad.shape == (2337, 7)


def test_steps_table_reads_in_duckdb(steps: tuple[Path, list[StepBlock]]) -> None:
    path, bs = steps
    with duckdb.connect() as con:
        rows = con.execute(
            "SELECT session_id, t_ns, q_rad, ee_quat_world_xyzw, wrench_ee_N "
            "FROM read_parquet(?) ORDER BY t_ns",
            [str(path)],
        ).fetchall()
        mean_q0 = con.execute("SELECT avg(q_rad[1]) FROM read_parquet(?)", [str(path)]).fetchone()
    assert len(rows) == 2337 and {r[0] for r in rows} == {"sess-01"}
    assert np.array_equal([r[1] for r in rows], joined(bs, "t_ns"))
    assert np.array_equal(np.array([r[2] for r in rows]), joined(bs, "q_rad"))
    assert np.array_equal(np.array([r[3] for r in rows]), joined(bs, "ee_quat_world_xyzw"))
    assert np.array_equal(np.array([r[4] for r in rows]), joined(bs, "wrench_ee_N"))
    assert mean_q0 is not None and mean_q0[0] == pytest.approx(joined(bs, "q_rad")[:, 0].mean())


def test_writes_are_deterministic_and_atomic(tmp_path: Path) -> None:
    bs = blocks(np.random.default_rng(4), (500,))
    a, b = tmp_path / "a.parquet", tmp_path / "b.parquet"
    tables.write_steps_table(a, "s", bs)
    tables.write_steps_table(b, "s", bs)
    assert a.read_bytes() == b.read_bytes()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.parquet", "b.parquet"]  # no tmp left
    before = a.read_bytes()
    with pytest.raises(SchemaError, match="t_ns must increase strictly"):
        tables.write_steps_table(a, "s", bs + bs)  # overlapping times: refused
    assert a.read_bytes() == before  # the old table is untouched
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.parquet", "b.parquet"]


def test_failed_write_leaves_old_file_and_no_temp(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "x.parquet"
    bs = blocks(np.random.default_rng(5), (10,))
    tables.write_steps_table(path, "s", bs)
    before = path.read_bytes()

    def half_write(table: pa.Table, where: pa.NativeFile, **_: object) -> None:
        where.write(b"PAR1 half a file")  # the table is encoded in memory, then written
        raise OSError("disk full")

    monkeypatch.setattr(tables.pq, "write_table", half_write)
    with pytest.raises(DatasetError, match=r"x\.parquet: atomic write failed: disk full"):
        tables.write_steps_table(path, "s", blocks(np.random.default_rng(6), (10,)))
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["x.parquet"]


def test_plans_and_corrections_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(7)
    plans = [
        PlanRecord(
            t_ns=i * 10**9,
            kind=("planned", "deformed")[i % 2],
            waypoints_rad=rng.normal(size=(w, 7)),
            waypoint_t_ns=i * 10**9 + np.arange(w, dtype=np.int64) * 5 * 10**8,
            ee_path_world_m=rng.normal(size=(w, 3)),
            theta=rng.normal(size=2),
        )
        for i, w in enumerate((31, 5, 0))
    ]
    rows = tables.rows_from_records("s1", plans[:2]) + tables.rows_from_records("s2", plans[2:])
    path = tmp_path / "plans.parquet"
    tables.write_rows_table(path, rows, tables.PLANS_SCHEMA)
    schema = pq.read_schema(path)
    assert schema.field("waypoints_rad").type == pa.list_(pa.list_(pa.float64(), 7))
    assert schema.field("theta").type == pa.list_(pa.float64())
    back = tables.read_records(path, PlanRecord)
    assert [sid for sid, _ in back] == ["s1", "s1", "s2"]
    for (_, got), want in zip(back, plans, strict=True):
        assert (got.t_ns, got.kind) == (want.t_ns, want.kind)
        for name in ("waypoints_rad", "waypoint_t_ns", "ee_path_world_m", "theta"):
            assert np.array_equal(getattr(got, name), getattr(want, name)), name
            assert getattr(got, name).shape == getattr(want, name).shape
    assert back[2][1].waypoints_rad.shape == (0, 7)
    with duckdb.connect() as con:
        n = con.execute(
            "SELECT len(waypoints_rad) FROM read_parquet(?) ORDER BY t_ns", [str(path)]
        ).fetchall()
    assert [r[0] for r in n] == [31, 5, 0]

    corr = [
        CorrectionRecord(
            index=0,
            t_start_ns=10,
            t_end_ns=500,
            n_samples=491,
            effort_l2_Nm=12.5,
            effort_abs_Nm=20.0,
            effort_force_Ns=1.5,
            peak_force_N=9.0,
            theta_before=np.array([1.0, 0.0]),
            theta_after=np.array([1.0, 0.4]),
        )
    ]
    cpath = tmp_path / "corrections.parquet"
    tables.write_rows_table(cpath, tables.rows_from_records("s1", corr), tables.CORRECTIONS_SCHEMA)
    ((sid, c),) = tables.read_records(cpath, CorrectionRecord)
    assert sid == "s1" and c.effort_l2_Nm == 12.5 and c.n_samples == 491
    assert np.array_equal(c.theta_after, [1.0, 0.4])
    rows_back = tables.read_rows_table(cpath)
    assert rows_back[0]["peak_force_N"] == 9.0 and rows_back[0]["theta_before"].dtype == np.float64


def test_generic_rows_table_for_sessions(tmp_path: Path) -> None:
    schema = pa.schema(
        [
            ("session_id", pa.string()),
            ("seed", pa.int64()),
            ("theta_star", pa.list_(pa.float64())),
            ("regret", pa.float64()),
        ]
    )
    rows = [
        {
            "session_id": "a",
            "seed": np.int64(1),
            "theta_star": np.array([1.0, 10.0]),
            "regret": 0.5,
        },
        {"session_id": "b", "seed": 2, "theta_star": [1.0, 1.0]},
    ]
    path = tmp_path / "sessions.parquet"
    tables.write_rows_table(path, rows, schema)
    back = tables.read_rows_table(path)
    assert back[0]["seed"] == 1 and np.array_equal(back[0]["theta_star"], [1.0, 10.0])
    assert back[1]["regret"] is None  # missing key -> null
    events = tables.rows_from_records("a", [EventRecord(t_ns=1, kind="replan", detail={"k": 2})])
    assert events[0]["detail"] == '{"k": 2}'
    with pytest.raises(SchemaError, match="row 0 has columns not in the schema: \\['bogus'\\]"):
        tables.write_rows_table(path, [{"session_id": "a", "bogus": 1}], schema)
    with pytest.raises(SchemaError, match="rows do not match the table schema"):
        tables.write_rows_table(path, [{"session_id": "a", "seed": "not a number"}], schema)


def test_reader_and_id_errors(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match=r"missing\.parquet: table not found"):
        tables.read_steps_table(tmp_path / "missing.parquet")
    bad = tmp_path / "bad.parquet"
    bad.write_bytes(b"not parquet at all")
    with pytest.raises(DatasetError, match=r"bad\.parquet: not a readable Parquet file"):
        tables.read_steps_table(bad)
    other = tmp_path / "other.parquet"
    pq.write_table(pa.table({"x": [1]}), other)
    with pytest.raises(DatasetError, match="missing columns"):
        tables.read_steps_table(other)
    for sid in ("../evil", "a/b", "", ".hidden", "x..y"):
        with pytest.raises(DatasetError, match="not a valid file name stem"):
            tables.steps_table_path(tmp_path, sid)
    made = tables.write_steps_table(tables.steps_table_path(tmp_path / "new", "s"), "s", [])
    assert made.is_file() and tables.read_steps_table(made)[1].q_rad.shape == (0, 7)


def test_sessions_table_with_string_lists_reads_back(tmp_path: Path) -> None:
    from phri_data.schema.sessions import SESSIONS_SCHEMA
    from phri_data.store.tables import read_rows_table, write_rows_table

    row = {"session_id": "s-1", "feature_names": ["efficiency", "cup"], "theta0": [1.0, 0.0]}
    write_rows_table(tmp_path / "sessions.parquet", [row], SESSIONS_SCHEMA)
    (back,) = read_rows_table(tmp_path / "sessions.parquet")
    assert back["feature_names"] == ["efficiency", "cup"]
    np.testing.assert_array_equal(back["theta0"], [1.0, 0.0])
