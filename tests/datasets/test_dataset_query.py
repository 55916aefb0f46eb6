"""`info`, `sql`, `merge` and `split` on recorded datasets; format-version policy."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from bad_corpus import S0, S1, rehash, set_value, tree_hashes

from phri_data.datasets.info import dataset_info, info_lines
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.datasets.merge import merge_datasets, split_dataset, split_key
from phri_data.datasets.sql import EFFORT_PER_LEARNER_AND_TASK, format_table, run_query
from phri_data.errors import ConfigError, DatasetError
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store import manifest as mf


def test_info_summarises_without_opening_mcaps(small: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(small, ds)
    for mcap in (ds / "sessions").glob("*.mcap"):  # same size, garbage content: never read
        mcap.write_bytes(b"\0" * mcap.stat().st_size)
    info = dataset_info(ds)
    assert (info.sessions, info.tasks, info.learners) == (2, {"cup": 2}, {"none": 2})
    assert info.duration_s == 6.0 and info.format_version == FORMAT_VERSION
    manifest = mf.read_manifest(ds)
    assert info.bytes == sum(e.bytes for e in manifest.files.values())
    text = "\n".join(info_lines(info))
    assert "sessions        2" in text and "cup   none     rational  2         6.0" in text


def test_sql_views_and_the_effort_query(small: Path) -> None:
    result = run_query(small, EFFORT_PER_LEARNER_AND_TASK)
    sessions = pq.read_table(small / "tables" / "sessions.parquet")
    mean = sum(sessions["effort_l2_Nm"].to_pylist()) / 2
    assert result.to_pylist() == [
        {"learner": "none", "task": "cup", "sessions": 2, "mean_effort_l2_Nm": pytest.approx(mean)}
    ]
    counts = run_query(small, "SELECT session_id, count(*) AS n FROM steps GROUP BY 1 ORDER BY 1")
    assert counts.to_pylist() == [{"session_id": S0, "n": 3000}, {"session_id": S1, "n": 3000}]
    joined = run_query(
        small,
        "SELECT s.task, count(*) AS plans FROM plans p JOIN sessions s USING (session_id) "
        "GROUP BY ALL",
    )
    assert joined.num_rows == 1 and joined["plans"][0].as_py() >= 2
    assert run_query(small, "SELECT count(*) AS c FROM corrections")["c"][0].as_py() >= 0
    text = format_table(run_query(small, "SELECT session_id, theta_star FROM sessions"), limit=1)
    assert "theta_star" in text and "[1, 1]" in text and "(2 rows, first 1 shown)" in text


@pytest.mark.parametrize(
    ("query", "message"),
    [
        ("COPY (SELECT 1) TO 'out.csv'", "only SELECT"),
        ("ATTACH 'other.duckdb'", "only SELECT"),
        ("CREATE TABLE t AS SELECT 1", "only SELECT"),
        ("SELECT 1; SELECT 2", "exactly one SELECT"),
        ("SELECT * FROM read_csv('/etc/passwd')", "Permission"),
        ("SELECT * FROM nosuchtable", "nosuchtable"),
        ("SELEC 1", "does not parse"),
    ],
)
def test_sql_is_read_only(small: Path, query: str, message: str) -> None:
    before = tree_hashes(small)
    with pytest.raises(DatasetError, match=message):
        run_query(small, query)
    assert tree_hashes(small) == before


def test_merge_then_split_round_trip(small: Path, mapped: Path, tmp_path: Path) -> None:
    inputs = {p: tree_hashes(p) for p in (small, mapped)}
    merged = merge_datasets([small, mapped], tmp_path / "merged")
    assert merged.sessions == 3
    assert all(tree_hashes(p) == h for p, h in inputs.items())  # inputs never change
    assert verify_dataset(merged.path).ok
    info = dataset_info(merged.path)
    assert (info.sessions, info.tasks, info.learners) == (
        3,
        {"cup": 2, "table": 1},
        {"none": 2, "map": 1},
    )
    manifest = mf.read_manifest(merged.path)
    assert [g["name"] for g in manifest.generator["merge"]] == ["corpus", "map"]
    for rel, entry in mf.read_manifest(small).files.items():
        if rel.startswith(("sessions/", "tables/steps/")):
            assert manifest.files[rel] == entry  # copied byte for byte
    parts = split_dataset(merged.path, "learner", tmp_path / "by-learner")
    assert [(p.path.name, p.sessions) for p in parts] == [("map", 1), ("none", 2)]
    for part in parts:
        assert verify_dataset(part.path).ok
    none = mf.read_manifest(tmp_path / "by-learner" / "none")
    assert none.sessions == (S0, S1) and none.generator["split"]["value"] == "none"
    tasks = split_dataset(merged.path, "task", tmp_path / "by-task")
    assert [p.path.name for p in tasks] == ["cup", "table"]
    people = split_dataset(merged.path, "participant", tmp_path / "by-participant")
    assert sum(p.sessions for p in people) == 3


def test_merge_refuses_colliding_ids_and_keeps_identical_sessions_once(
    small: Path, tmp_path: Path
) -> None:
    twin = tmp_path / "twin"
    shutil.copytree(small, twin)
    same = merge_datasets([small, twin], tmp_path / "same")
    assert same.sessions == 2 and len(same.notes) == 2
    set_value(twin / "tables" / "sessions.parquet", "regret", 0, 123.0)
    rehash(twin, "tables/sessions.parquet")
    with pytest.raises(
        DatasetError, match=rf"different content: \['{S0}'\] \(1 in all\).*never renamed"
    ):
        merge_datasets([small, twin], tmp_path / "clash")
    assert not (tmp_path / "clash").exists()
    assert not list(tmp_path.glob("clash.tmp-*"))
    with pytest.raises(ConfigError, match="not an empty directory"):
        merge_datasets([small, twin], tmp_path / "same")
    with pytest.raises(ConfigError, match="overlaps"):
        merge_datasets([small, twin], twin / "inside")
    with pytest.raises(ConfigError, match="--by 'seed'"):
        split_dataset(small, "seed", tmp_path / "x")


def test_merge_checks_every_copied_byte(small: Path, tmp_path: Path) -> None:
    bad = tmp_path / "bad"
    shutil.copytree(small, bad)
    steps = bad / "tables" / "steps" / f"{S1}.parquet"
    data = bytearray(steps.read_bytes())
    data[len(data) // 2] ^= 1
    steps.write_bytes(bytes(data))
    with pytest.raises(DatasetError, match=rf"{S1}\.parquet: content differs"):
        merge_datasets([bad, small], tmp_path / "out")
    assert not (tmp_path / "out").exists()


def test_participants_are_shared_across_learners() -> None:
    row = {"human": "rational", "human_params_json": '{"k": 1}', "task": "cup"}
    assert split_key(row, "participant") == split_key({**row, "learner": "map"}, "participant")
    assert split_key({**row, "participant": "P07"}, "participant") == "P07"
    assert split_key({"task": None}, "task") == "unknown"


@pytest.mark.parametrize(
    ("version", "readable"),
    [
        ("1.0.0", True),
        ("1.1.7", True),
        ("1.2.0", True),
        ("1.3.0", True),
        ("1.4.0", True),
        ("2.0.0", False),
        ("0.9.0", False),
    ],
)
def test_format_version_policy(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path, version: str, readable: bool
) -> None:
    """With this package at 1.2.0: older and newer minors are read, other majors refused."""
    monkeypatch.setattr(mf, "FORMAT_VERSION", "1.2.0")
    (tmp_path / "dataset.json").write_text(
        json.dumps(
            {
                "format_version": version,
                "name": "n",
                "created_by": "x",
                "generator": {},
                "sessions": [],
                "files": {},
            }
        )
    )
    if readable:
        assert mf.read_manifest(tmp_path).format_version == version
    else:
        with pytest.raises(DatasetError, match=rf"{version} is an? (newer|older) major.*1\.2\.0"):
            mf.read_manifest(tmp_path)


def test_a_sessions_table_with_an_unknown_row_is_refused(small: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(small, ds)
    path = ds / "tables" / "sessions.parquet"
    table = pq.read_table(path)
    ids = table["session_id"].to_pylist()
    ids[1] = "ghost-0001"
    pq.write_table(table.set_column(0, "session_id", pa.array(ids)), path)
    rehash(ds, "tables/sessions.parquet")
    with pytest.raises(DatasetError, match=r"not in dataset\.json.*ghost-0001"):
        dataset_info(ds)
