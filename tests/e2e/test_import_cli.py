"""`phri import` end to end: a subset of the real logs, replay evaluation on it, bad input."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from helpers import run_cli

from phri_data.cli.demo_cmd import _study_logs_section
from phri_data.datasets.reader import open_dataset

ONLY = "corl2017-p01-cup-*,corl2017-optimal-cup"


@pytest.fixture(scope="module")
def imported(shared_datasets: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("import") / "corl"
    folder = shared_datasets / "iact_corl2017"
    from phri_data.cli.main import main

    assert main(["import", "iact-corl2017", str(folder), "--out", str(out), "--only", ONLY,
                 "--quiet"]) == 0  # fmt: skip
    return out


def test_import_writes_a_dataset_and_says_where(
    capsys: pytest.CaptureFixture[str], shared_datasets: Path, tmp_path: Path
) -> None:
    out = tmp_path / "hri"
    folder = shared_datasets / "iact_hri2018"
    r = run_cli(capsys, "import", "iact-hri2018", str(folder), "--out", str(out),
                "--only", "hri2018-p00-*1", "--quiet")  # fmt: skip
    assert r.code == 0, r.err
    assert f"imported 4 sessions (0 reference) from {folder} to {out}" in r.out
    assert "ignored replanned/replanned01A1.csv" in r.err
    ds = open_dataset(out)
    assert [e.session_id for e in ds] == [
        "hri2018-p00-cup-table-A1",
        "hri2018-p00-cup-table-B1",
        "hri2018-p00-hri-table-A1",
        "hri2018-p00-hri-table-B1",
    ]
    again = run_cli(capsys, "import", "iact-hri2018", str(folder), "--out", str(out), "--quiet")
    assert again.code == 2 and "not empty (use --overwrite)" in again.err


def test_replay_evaluation_on_imported_logs(
    capsys: pytest.CaptureFixture[str], imported: Path, tmp_path: Path
) -> None:
    out = tmp_path / "eval"
    r = run_cli(capsys, "evaluate", str(imported), "--learners", "map,none", "--mode", "replay",
                "--out", str(out), "--quiet")  # fmt: skip
    assert r.code == 0, r.err
    rows = pq.read_table(out / "metrics.parquet").to_pylist()
    sessions = {row["session_id"] for row in rows}
    assert "corl2017-optimal-cup" not in sessions  # a reference is not replayed
    assert len(sessions) == 4 and {row["learner"] for row in rows} == {"map", "none"}
    assert all(row["final_regret"] is not None for row in rows)
    thetas = pq.read_table(out / "thetas.parquet").to_pylist()
    map_b1 = [
        t for t in thetas if t["session_id"] == "corl2017-p01-cup-B1" and t["learner"] == "map"
    ]
    steps = open_dataset(imported).steps("corl2017-p01-cup-B1")
    assert len(map_b1) == len(steps) + 1  # θ̂ after reset, then one per logged row
    report = (out / "report.md").read_text()
    assert "## Replay on real study logs: learners vs the study robot's online weights" in report
    assert "Learning Robot Objectives from Physical Human Interaction. CoRL 2017" in report
    assert "| cup | map | map | 2 |" in report  # B sessions (the study robot learned: map)
    assert "Reference sessions (optimal demonstrations without interaction) left out: 1." in report
    facts = json.loads((out / "evaluation.json").read_text())
    assert facts["reference_sessions"] == ["corl2017-optimal-cup"]


def test_closed_loop_on_real_logs_is_refused(
    capsys: pytest.CaptureFixture[str], imported: Path, tmp_path: Path
) -> None:
    r = run_cli(capsys, "evaluate", str(imported), "--mode", "closed-loop", "--out",
                str(tmp_path / "e"), "--quiet")  # fmt: skip
    assert r.code == 2 and "cannot be re-simulated" in r.err and "--twins" in r.err
    assert len(r.err.strip().splitlines()) == 1


def test_bad_input_exit_2_and_skip_invalid(
    capsys: pytest.CaptureFixture[str], shared_datasets: Path, tmp_path: Path
) -> None:
    study = tmp_path / "iact_corl2017"
    src = shared_datasets / "iact_corl2017"
    for kind in ("force", "tracked", "original", "weights", "deformed"):
        (study / kind).mkdir(parents=True)
        for path in src.glob(f"{kind}/{kind}01[AB]1.csv"):
            shutil.copy2(path, study / kind / path.name)
    (study / "weights" / "weights01B1.csv").unlink()
    out = tmp_path / "out"
    r = run_cli(capsys, "import", "iact-corl2017", str(study), "--out", str(out), "--quiet")
    assert r.code == 2
    assert r.err.startswith("phri: error: ") and len(r.err.strip().splitlines()) == 1
    assert "weights/weights01B1.csv: file is missing" in r.err
    assert not out.exists()
    r = run_cli(capsys, "import", "iact-corl2017", str(study), "--out", str(out), "--quiet",
                "--skip-invalid")  # fmt: skip
    assert r.code == 0, r.err
    assert "phri: skipped invalid corl2017-p00-cup-B1:" in r.err
    assert "imported 1 sessions" in r.out
    assert not list(out.rglob("*cup-B1*"))


def test_help_has_a_real_example(capsys: pytest.CaptureFixture[str]) -> None:
    r = run_cli(capsys, "import", "--help")
    assert r.code == 0
    assert "phri import iact-corl2017 ../shared/datasets/iact_corl2017 --out" in r.out


def test_demo_section_skips_without_logs(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    _study_logs_section(tmp_path / "study-logs", tmp_path / "nowhere", quiet=True)
    out = capsys.readouterr().out
    assert f"real study logs: none at {tmp_path / 'nowhere'}" in out and "skipped" in out
    assert not (tmp_path / "study-logs").exists()
