"""`evaluate`: replay and closed-loop scores, not-applicable rows, determinism, safety."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from test_reader import corrupt_steps

from phri_data.datasets.reader import open_dataset
from phri_data.errors import DatasetError, EvaluationError
from phri_data.evaluators.evaluate import EvaluationResult, evaluate
from phri_data.evaluators.replay import REPLAY_METRICS
from phri_data.metrics import KEY_COLUMNS, METRIC_COLUMNS

LEARNERS = ["map", "none"]


def _tree(root: Path) -> dict[str, str]:
    return {
        p.relative_to(root).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def _logged(dataset: Path) -> dict[str, dict[str, object]]:
    rows = pq.read_table(dataset / "tables" / "sessions.parquet").to_pylist()
    return {str(r["session_id"]): r for r in rows}


@pytest.fixture(scope="module")
def closed_loop(
    small_dataset: Path, tmp_path_factory: pytest.TempPathFactory
) -> tuple[EvaluationResult, dict[str, str]]:
    """Closed-loop map + none with --jobs 1, and the dataset's file hashes before it ran."""
    before = _tree(small_dataset)
    out = tmp_path_factory.mktemp("closed") / "eval"
    return evaluate(small_dataset, LEARNERS, "closed-loop", out, jobs=1), before


@pytest.fixture(scope="module")
def replay(small_dataset: Path, tmp_path_factory: pytest.TempPathFactory) -> EvaluationResult:
    out = tmp_path_factory.mktemp("replay") / "eval"
    return evaluate(small_dataset, LEARNERS, "replay", out, jobs=2, n_resamples=999)


def test_metrics_table_has_keys_status_and_exactly_the_design_metric_columns(
    closed_loop: tuple[EvaluationResult, dict[str, str]],
) -> None:
    result = closed_loop[0]
    table = pq.read_table(result.out_dir / "metrics.parquet")
    assert table.column_names == [*KEY_COLUMNS, "status", *METRIC_COLUMNS]
    assert table.num_rows == 4 * len(LEARNERS)
    assert table.to_pylist() == result.metrics


def test_closed_loop_with_the_recorded_learner_reproduces_every_logged_metric(
    small_dataset: Path, closed_loop: tuple[EvaluationResult, dict[str, str]]
) -> None:
    logged = _logged(small_dataset)
    checked = 0
    for row in closed_loop[0].metrics:
        rec = logged[row["session_id"]]
        if row["learner"] == rec["learner"]:
            assert row["status"] == "ok"
            assert {m: row[m] for m in METRIC_COLUMNS} == {m: rec[m] for m in METRIC_COLUMNS}
            checked += 1
    assert checked == 4


def test_closed_loop_map_lowers_effort_against_none_on_the_same_participant(
    closed_loop: tuple[EvaluationResult, dict[str, str]],
) -> None:
    rows = {(r["session_id"], r["learner"]): r for r in closed_loop[0].metrics}
    sid = "table-map-rational-s4-0000"
    assert rows[sid, "map"]["effort_l2_Nm"] < rows[sid, "none"]["effort_l2_Nm"]
    assert rows[sid, "map"]["weight_path"] > 0.0 == rows[sid, "none"]["weight_path"]


def test_replay_of_map_on_its_own_session_reproduces_what_it_learned_online(
    small_dataset: Path, replay: EvaluationResult
) -> None:
    logged = _logged(small_dataset)
    sid = "table-map-rational-s4-0000"
    row = next(r for r in replay.metrics if r["session_id"] == sid and r["learner"] == "map")
    for metric in METRIC_COLUMNS:
        if metric in REPLAY_METRICS:
            assert row[metric] == pytest.approx(logged[sid][metric], rel=1e-12, abs=1e-12)
        else:
            assert row[metric] is None, metric
    thetas = pq.read_table(replay.out_dir / "thetas.parquet").to_pylist()
    mine = [t for t in thetas if t["session_id"] == sid and t["learner"] == "map"]
    assert [t["t_s"] for t in mine] == pytest.approx(np.arange(61) * 0.1)
    assert mine[0]["theta"] == logged[sid]["theta0"]
    assert mine[-1]["theta"] == logged[sid]["theta_final"]


def test_a_learner_that_does_not_apply_gets_a_not_applicable_row(
    replay: EvaluationResult, closed_loop: tuple[EvaluationResult, dict[str, str]]
) -> None:
    for result in (replay, closed_loop[0]):
        rows = [r for r in result.metrics if r["task"] == "transport"]
        by_learner = {r["learner"]: r for r in rows}
        assert by_learner["map"]["status"] == "not-applicable"
        assert all(by_learner["map"][m] is None for m in METRIC_COLUMNS)
        assert by_learner["none"]["status"] == "ok"
        assert not any(s["task"] == "transport" and s["learner"] == "map" for s in result.summary)
    report = (closed_loop[0].out_dir / "report.md").read_text()
    assert "`map` does not apply to task `transport`" in report


def test_outputs_are_byte_identical_for_any_number_of_jobs(
    small_dataset: Path,
    closed_loop: tuple[EvaluationResult, dict[str, str]],
    tmp_path: Path,
) -> None:
    first = closed_loop[0].out_dir
    evaluate(small_dataset, LEARNERS, "closed-loop", tmp_path / "eval", jobs=2)
    assert _tree(tmp_path / "eval") == _tree(first)
    names = set(_tree(first))
    assert {"metrics.parquet", "thetas.parquet", "summary.parquet", "report.md"} <= names
    assert {"plots/effort_l2_Nm.png", "plots/interaction_time_s.png", "plots/regret.png"} <= names
    assert {"plots/theta_cup.png", "plots/theta_table.png", "evaluation.json"} <= names


def test_the_input_dataset_is_never_modified(
    small_dataset: Path,
    closed_loop: tuple[EvaluationResult, dict[str, str]],
    replay: EvaluationResult,
) -> None:
    assert _tree(small_dataset) == closed_loop[1]


def test_outputs_describe_the_run_and_hash_every_file(
    closed_loop: tuple[EvaluationResult, dict[str, str]],
) -> None:
    out = closed_loop[0].out_dir
    facts = json.loads((out / "evaluation.json").read_text())
    assert facts["mode"] == "closed-loop" and facts["learners"] == LEARNERS
    files = _tree(out)
    assert facts["files"] == {k: v for k, v in files.items() if k != "evaluation.json"}
    for rel in files:
        if rel.endswith(".png"):
            assert (out / rel).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    report = (out / "report.md").read_text()
    assert "Repeated-measures ANOVA" in report and "## Task `cup`" in report


def test_an_invalid_session_stops_the_run_before_anything_is_written(
    dataset_copy: Path, tmp_path: Path
) -> None:
    sid = open_dataset(dataset_copy).sessions[1].session_id
    corrupt_steps(dataset_copy, sid, "wrench_ee_N", 10, float("nan"))
    out = tmp_path / "eval"
    with pytest.raises(DatasetError, match=r"wrench_ee_N.*not finite"):
        evaluate(dataset_copy, LEARNERS, "replay", out)
    assert not out.exists()


def test_skip_invalid_reports_the_session_and_evaluates_the_rest(
    dataset_copy: Path, tmp_path: Path
) -> None:
    ds = open_dataset(dataset_copy)
    bad, good = ds.sessions[1].session_id, ds.sessions[2].session_id
    corrupt_steps(dataset_copy, bad, "tau_human_Nm", 10, float("inf"))
    result = evaluate(
        dataset_copy,
        ["none"],
        "replay",
        tmp_path / "eval",
        jobs=2,
        skip_invalid=True,
        n_resamples=99,
    )
    assert list(result.skipped) == [bad] and "tau_human_Nm" in result.skipped[bad]
    assert bad not in {r["session_id"] for r in result.metrics}
    assert good in {r["session_id"] for r in result.metrics}
    report = (tmp_path / "eval" / "report.md").read_text()
    assert "Skipped sessions (invalid)" in report and bad in report


def test_output_folder_rules(small_dataset: Path, dataset_copy: Path, tmp_path: Path) -> None:
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "keep.txt").write_text("mine")
    with pytest.raises(EvaluationError, match="not empty"):
        evaluate(dataset_copy, ["none"], "replay", busy)
    with pytest.raises(EvaluationError, match="not a phri-data evaluation"):
        evaluate(dataset_copy, ["none"], "replay", busy, overwrite=True)
    assert [p.name for p in busy.iterdir()] == ["keep.txt"]
    with pytest.raises(EvaluationError, match="inside the dataset"):
        evaluate(dataset_copy, ["none"], "replay", dataset_copy / "eval")
    with pytest.raises(EvaluationError, match="contains the dataset"):
        evaluate(dataset_copy, ["none"], "replay", tmp_path, overwrite=True)
    out = tmp_path / "eval"
    evaluate(dataset_copy, ["none"], "replay", out, jobs=2, n_resamples=99)
    (out / "notes.txt").write_text("user file")
    (out / "plots" / "stale.png").write_bytes(b"old")
    evaluate(dataset_copy, ["none"], "replay", out, jobs=2, overwrite=True, n_resamples=99)
    assert not (out / "plots" / "stale.png").exists()  # previous outputs are replaced
    assert (out / "notes.txt").read_text() == "user file"  # other files are kept
    assert "stale.png" not in (out / "evaluation.json").read_text()


def test_bad_arguments_are_one_line_errors(dataset_copy: Path, tmp_path: Path) -> None:
    out = tmp_path / "eval"
    with pytest.raises(EvaluationError, match=r"unknown learner 'mapp'; valid: .*map.*none"):
        evaluate(dataset_copy, ["mapp", "none"], "replay", out)
    with pytest.raises(EvaluationError, match="--mode 'open-loop'"):
        evaluate(dataset_copy, ["none"], "open-loop", out)
    with pytest.raises(EvaluationError, match="--jobs"):
        evaluate(dataset_copy, ["none"], "replay", out, jobs=0)
    with pytest.raises(EvaluationError, match="more than once"):
        evaluate(dataset_copy, ["none", "none"], "replay", out)
    assert not out.exists()


def test_every_registered_learner_replays_or_is_marked_not_applicable(
    small_dataset: Path, tmp_path: Path
) -> None:
    from phri_data.learners import LEARNERS
    from phri_data.tasks import TASKS

    names = LEARNERS.names()
    result = evaluate(small_dataset, names, "replay", tmp_path / "eval", jobs=2, n_resamples=99)
    assert len(result.metrics) == 4 * len(names)
    for row in result.metrics:
        applies = LEARNERS.get(row["learner"])().applies_to(TASKS.get(row["task"]).kind)
        assert row["status"] == ("ok" if applies else "not-applicable")
        values = [row[m] for m in METRIC_COLUMNS if row[m] is not None]
        assert all(np.isfinite(values)), row
        if not applies:
            assert not values
