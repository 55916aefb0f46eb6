"""Whole study folders: no session lost, the dataset opens, study results reproduced."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from study_files import CORL_NAME, HRI_NAME, combinations

from phri_data.datasets.reader import open_dataset
from phri_data.importers.run import ImportResult
from phri_data.importers.summary import corl_table
from phri_data.store.manifest import read_manifest, verify_files


def _keys(result: ImportResult) -> set[tuple[int, int, str, int]]:
    keys = set()
    for row in result.rows:
        facts = json.loads(row["human_params_json"])
        if facts["role"] == "participant":
            keys.add((facts["participant"], facts["study_task"], facts["method"], facts["attempt"]))
    return keys


def test_every_corl2017_session_imports(corl_folder: Path, corl_full: ImportResult) -> None:
    expected = combinations(corl_folder, CORL_NAME)
    assert len(expected) == 197
    assert _keys(corl_full) == expected
    references = sorted(r["session_id"] for r in corl_full.rows if r["human"] == "reference")
    n_demos = len(list(corl_folder.glob("task?.csv")))
    assert n_demos == 3 and len(references) == n_demos
    assert references == [
        "corl2017-optimal-cup",
        "corl2017-optimal-laptop",
        "corl2017-optimal-table",
    ]
    assert len(corl_full.session_ids) == len(expected) + n_demos
    assert corl_full.skipped == {}


def test_every_hri2018_session_imports(hri_folder: Path, hri_full: ImportResult) -> None:
    expected = combinations(hri_folder, HRI_NAME)
    assert len(expected) == 96
    assert _keys(hri_full) == expected
    assert {p for p, *_ in expected} == set(range(12))
    assert len(hri_full.session_ids) == 96 and hri_full.skipped == {}
    assert hri_full.ignored == ["replanned/replanned01A1.csv (not a .json file of replanned/)"]
    tasks = {r["task"] for r in hri_full.rows}
    assert tasks == {"hri-table", "cup-table"}
    learners = {r["learner"] for r in hri_full.rows}
    assert learners == {"map", "map-onefeat"}


@pytest.mark.parametrize("which", ["corl_full", "hri_full"])
def test_dataset_opens_and_verifies(which: str, request: pytest.FixtureRequest) -> None:
    result: ImportResult = request.getfixturevalue(which)
    ds = open_dataset(result.out_dir)
    assert [e.session_id for e in ds] == result.session_ids
    manifest = read_manifest(result.out_dir)
    assert verify_files(result.out_dir, manifest) == []
    for rel in manifest.files:
        assert not Path(rel).is_absolute()
    for sid in result.session_ids[:: max(1, len(result.session_ids) // 8)]:
        ds.check_session(sid)
        assert f"sessions/{sid}.mcap" in manifest.files
    for row in result.rows:
        assert row["config_json"] is None  # a real session cannot be re-simulated
        assert np.isfinite(row["effort_l2_Nm"]) and np.isfinite(row["task_cost"])
        assert row["source"] == result.importer


def test_corl2017_learning_lowers_effort_and_interaction_time(corl_full: ImportResult) -> None:
    """The study's result on its own logs: method B (learning) needs less effort and less
    interaction time than A (impedance only) in each of the three tasks."""
    for task in ("cup", "table", "laptop"):
        means = {}
        for learner in ("none", "map"):
            rows = [r for r in corl_full.rows if r["task"] == task and r["learner"] == learner]
            assert len(rows) == 20
            means[learner] = {
                m: float(np.mean([r[m] for r in rows]))
                for m in ("effort_l2_Nm", "effort_abs_Nm", "interaction_time_s")
            }
        for metric in ("effort_l2_Nm", "effort_abs_Nm", "interaction_time_s"):
            assert means["map"][metric] < means["none"][metric], (task, metric, means)
    text = corl_table(corl_full.out_dir)
    assert "ratio A / B (here vs Bajcsy et al., CoRL 2017)" in text
    assert "  cup     effort 2.65 (paper 2.7), interaction time 2.29 (paper 2.3)" in text


def test_recorded_weights_and_theta_metrics(
    corl_full: ImportResult, hri_full: ImportResult
) -> None:
    by_id = {r["session_id"]: r for r in [*corl_full.rows, *hri_full.rows]}
    none = by_id["corl2017-p01-cup-A1"]
    assert none["theta_final"] == [1.0, 0.0] and none["weight_path"] == 0.0
    learned = by_id["corl2017-p01-cup-B1"]  # weights11B1.csv ends at 0.921898
    assert learned["theta_final"] == [1.0, 0.921898]
    assert learned["final_regret"] is not None and learned["theta_l2"] == pytest.approx(0.078102)
    hri = by_id["hri2018-p00-cup-table-A1"]  # weights02A1.csv: last row 18.06, 0.131554, 1.0
    assert hri["theta_final"] == [1.0, 0.131554, 1.0]
    table = json.loads(by_id["hri2018-p00-hri-table-A1"]["human_params_json"])
    assert table["study_weights_final"] == [-1.0, 1.0]
    assert by_id["hri2018-p00-hri-table-A1"]["theta_final"] == [1.0, -1.0, 1.0]
    ref = by_id["corl2017-optimal-table"]
    assert ref["theta_final"] is None and ref["final_regret"] is None
    assert ref["effort_l2_Nm"] == 0.0 and ref["interaction_time_s"] == 0.0
