"""`open_dataset`: manifest and table checks, per-session validity, steps and configs."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from phri_data.datasets.reader import open_dataset
from phri_data.errors import DatasetError
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.file_table import FileEntry
from phri_data.store.manifest import commit_manifest, read_manifest


def corrupt_steps(dataset: Path, session_id: str, column: str, row: int, value: float) -> Path:
    """Overwrite the first value of one row of a fixed-size-list steps column, bypassing the
    package's writer (which refuses non-finite samples), as a foreign tool might."""
    path = dataset / "tables" / "steps" / f"{session_id}.parquet"
    table = pq.read_table(path)
    col = table.column(column).combine_chunks()
    width = col.type.list_size
    flat = np.array(col.flatten().to_numpy(), dtype=np.float64, copy=True)
    flat[row * width] = value
    new = pa.FixedSizeListArray.from_arrays(pa.array(flat), width)
    pq.write_table(table.set_column(table.column_names.index(column), column, new), path)
    return path


def relist(dataset: Path, rel: str) -> None:
    """Update dataset.json's size and sha256 of ``rel`` (a careless but consistent edit)."""
    m = read_manifest(dataset)
    data = (dataset / rel).read_bytes()
    entry = FileEntry(sha256=hashlib.sha256(data).hexdigest(), bytes=len(data))
    commit_manifest(dataset, dataclasses.replace(m, files={**m.files, rel: entry}))


def test_opens_the_sessions_in_manifest_order_with_rows_steps_and_configs(
    small_dataset: Path,
) -> None:
    ds = open_dataset(small_dataset)
    ids = [e.session_id for e in ds]
    assert ids == list(read_manifest(small_dataset).sessions)
    assert [e.task for e in ds] == ["table", "cup", "cup", "transport"]
    sid = ids[0]
    ds.check_session(sid)
    steps = ds.steps(sid)
    assert len(steps) == 6000 and steps.q_rad.shape == (6000, 7)
    cfg = ds.config(sid)
    assert (cfg.session_id, cfg.task, cfg.learner, cfg.seed, cfg.duration_s) == (
        sid,
        "table",
        "map",
        4,
        6.0,
    )
    assert ds.session(sid).row is not None and ds.session(sid).row["learner"] == "map"  # type: ignore[index]


def test_a_folder_without_manifest_is_not_a_dataset(tmp_path: Path) -> None:
    with pytest.raises(DatasetError, match="not a phri-data dataset"):
        open_dataset(tmp_path)


def test_a_newer_major_format_version_is_refused_naming_both(dataset_copy: Path) -> None:
    manifest = dataset_copy / "dataset.json"
    obj = json.loads(manifest.read_text())
    obj["format_version"] = "3.0.0"
    manifest.write_text(json.dumps(obj))
    with pytest.raises(DatasetError, match=rf"3\.0\.0.*newer.*{re.escape(FORMAT_VERSION)}"):
        open_dataset(dataset_copy)


def test_a_missing_sessions_table_is_named(dataset_copy: Path) -> None:
    (dataset_copy / "tables" / "sessions.parquet").unlink()
    with pytest.raises(
        DatasetError, match=r"sessions\.parquet: listed in dataset.json but missing"
    ):
        open_dataset(dataset_copy)


def test_a_missing_steps_table_makes_only_that_session_invalid(dataset_copy: Path) -> None:
    ds = open_dataset(dataset_copy)
    bad = ds.sessions[1].session_id
    (dataset_copy / "tables" / "steps" / f"{bad}.parquet").unlink()
    ds.check_session(ds.sessions[0].session_id)
    with pytest.raises(DatasetError, match=rf"{bad}\.parquet: table not found"):
        ds.check_session(bad)


@pytest.mark.parametrize(
    ("column", "value"),
    [("wrench_ee_N", np.nan), ("tau_human_Nm", np.inf), ("q_rad", -np.inf)],
)
def test_non_finite_samples_make_a_session_invalid_naming_file_and_column(
    dataset_copy: Path, column: str, value: float
) -> None:
    sid = open_dataset(dataset_copy).sessions[2].session_id
    path = corrupt_steps(dataset_copy, sid, column, 1234, value)
    with pytest.raises(DatasetError) as err:
        open_dataset(dataset_copy).check_session(sid)
    message = str(err.value)
    assert str(path) in message and repr(column) in message and "row 1234" in message


def test_bad_config_json_is_named(dataset_copy: Path) -> None:
    path = dataset_copy / "tables" / "sessions.parquet"
    table = pq.read_table(path)
    configs = table.column("config_json").to_pylist()
    configs[0] = "{not json"
    configs[1] = json.dumps({**json.loads(configs[1]), "warp_drive": 1})
    idx = table.column_names.index("config_json")
    pq.write_table(table.set_column(idx, "config_json", pa.array(configs, pa.string())), path)
    with pytest.raises(DatasetError, match=r"sessions\.parquet: \d+ bytes, dataset.json says"):
        open_dataset(dataset_copy)
    relist(dataset_copy, "tables/sessions.parquet")
    ds = open_dataset(dataset_copy)
    with pytest.raises(DatasetError, match=r"sessions\.parquet.*config_json.*not JSON"):
        ds.config(ds.sessions[0].session_id)
    with pytest.raises(DatasetError, match=r"unknown keys.*warp_drive"):
        ds.config(ds.sessions[1].session_id)


def test_a_session_listed_without_a_row_is_invalid(dataset_copy: Path) -> None:
    m = read_manifest(dataset_copy)
    commit_manifest(dataset_copy, dataclasses.replace(m, sessions=(*m.sessions, "ghost-0001")))
    ds = open_dataset(dataset_copy)
    with pytest.raises(DatasetError, match=r"ghost-0001.*has no row"):
        ds.check_session("ghost-0001")
