"""`phri calibrate` end to end: files, byte-identical reruns, resume after SIGKILL, bad input,
and `phri record --human-params` with the fitted file."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from helpers import run_cli, run_script

from phri_data.calibration.journal import JOURNAL_NAME
from phri_data.humans.params_file import read_human_params

HEAD = '{"format": "phri-data human parameters 1", "model": '
SMALL = ("--tasks", "cup", "--participants", "1", "--popsize", "2", "--quiet")


@pytest.fixture(scope="module")
def calibrated(corl_small: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cal") / "out"
    done = run_script("calibrate", str(corl_small), *SMALL, "--budget", "6", "--out", str(out))
    assert done.returncode == 0, done.stderr
    assert "loss" in done.stdout and "realism" in done.stdout
    return out


def test_calibrate_writes_its_files(calibrated: Path) -> None:
    for name in ("human_params.json", "report.md", "behaviour.parquet", "plots/calibration.png"):
        assert (calibrated / name).is_file(), name
    doc = read_human_params(calibrated / "human_params.json")
    assert doc.model == "rational" and "max_force_N" in doc.params
    assert doc.calibration["fitted_on"]["condition"] == "A"
    assert doc.calibration["evaluations"] == 6
    assert "| cup | effort_l2_Nm |" in (calibrated / "report.md").read_text()


def test_rerun_resumes_and_gives_the_same_bytes(
    calibrated: Path, corl_small: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = {n: (calibrated / n).read_bytes() for n in ("human_params.json", "report.md")}
    r = run_cli(
        capsys, "calibrate", str(corl_small), *SMALL, "--budget", "6", "--out", str(calibrated)
    )
    assert r.code == 0, r.err
    assert "resumed: 6 evaluations" in r.out
    for name, data in before.items():
        assert (calibrated / name).read_bytes() == data, name


def test_a_killed_calibration_resumes_to_the_same_result(
    calibrated: Path, corl_small: Path, tmp_path: Path
) -> None:
    out = tmp_path / "killed"
    args = ("calibrate", str(corl_small), *SMALL, "--budget", "6", "--out", str(out))
    cmd = [sys.executable, "-m", "phri_data.cli.main", *args]
    proc = subprocess.Popen(
        cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True
    )
    journal = out / JOURNAL_NAME
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_file() and journal.read_bytes().count(b"\n") >= 3:  # spec + 2 entries
            break
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "human_params.json").exists()  # only a finished fit writes it
    done = run_script(*args)
    assert done.returncode == 0, done.stderr
    assert "resumed:" in done.stdout
    assert (out / "human_params.json").read_bytes() == (
        calibrated / "human_params.json"
    ).read_bytes()


def test_record_with_the_fitted_parameters(
    calibrated: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    params = calibrated / "human_params.json"
    r = run_cli(
        capsys,
        "record",
        "--task",
        "cup",
        "--human-params",
        str(params),
        "--same-participant",
        "--human-param",
        "beta=7",
        "--duration",
        "2",
        "--out",
        str(tmp_path / "rec"),
        "--quiet",
    )
    assert r.code == 0, r.err
    row = pq.read_table(tmp_path / "rec" / "tables" / "sessions.parquet").to_pylist()[0]
    logged = json.loads(row["human_params_json"])
    fitted = read_human_params(params).params
    assert logged["beta"] == 7.0  # --human-param on top of the file
    for key, value in fitted.items():
        if key != "beta":
            assert logged[key] == pytest.approx(value), key


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("--budget", "2"), "--budget 2: too small"),
        (("--fit", "nope"), "--fit 'nope'"),
        (("--condition", "Z"), "condition 'Z'"),
        (("--jobs", "0"), "--jobs must be between"),
    ],
)
def test_calibrate_bad_input(
    corl_small: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    args: tuple[str, ...],
    message: str,
) -> None:
    r = run_cli(capsys, "calibrate", str(corl_small), *SMALL, "--out", str(tmp_path / "o"), *args)
    assert r.code == 2 and message in r.err and len(r.err.strip().splitlines()) == 1, r.err
    assert not (tmp_path / "o").exists()


def test_calibrate_refuses_a_simulated_dataset_and_a_foreign_folder(
    tmp_path: Path, corl_small: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sim = tmp_path / "sim"
    assert (
        run_cli(
            capsys, "record", "--task", "cup", "--duration", "1", "--out", str(sim), "--quiet"
        ).code
        == 0
    )
    r = run_cli(capsys, "calibrate", str(sim), "--out", str(tmp_path / "o"))
    assert r.code == 2 and "no participant session in condition 'A'" in r.err, r.err
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    r = run_cli(capsys, "calibrate", str(corl_small), "--out", str(foreign))
    assert r.code == 2 and "holds no calibration" in r.err
    assert (foreign / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (None, "no such file"),
        ("{not json", "not JSON"),
        (
            HEAD + '"rational", "params": {"max_force_N": -3}}',
            "max_force_N=-3.0 is out of range",
        ),
        (
            HEAD + '"rational", "params": {"max_force_N": "big"}}',
            "'params.max_force_N' = 'big'",
        ),
        (HEAD + '"robot", "params": {}}', "robot"),
    ],
)
def test_record_bad_human_params_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str | None, message: str
) -> None:
    path = tmp_path / "h.json"
    if content is not None:
        path.write_text(content)
    r = run_cli(
        capsys, "record", "--task", "cup", "--human-params", str(path), "--out", str(tmp_path / "o")
    )
    assert r.code == 2 and message in r.err and str(path) in r.err, r.err
    assert len(r.err.strip().splitlines()) == 1


@pytest.fixture(scope="module")
def twins(calibrated: Path, corl_small: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("twins") / "out"
    start = str(calibrated / "human_params.json")
    args = ("--budget", "4", "--per-participant", "--start", start, "--out", str(out))
    done = run_script("calibrate", str(corl_small), *SMALL, *args)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count(": loss ") == 3
    return out / "twins.json"


def test_closed_loop_on_real_sessions_with_their_twins(
    twins: Path, corl_small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "ev"
    r = run_cli(
        capsys,
        "evaluate",
        str(corl_small),
        "--learners",
        "none,map",
        "--mode",
        "closed-loop",
        "--twins",
        str(twins),
        "--out",
        str(out),
        "--jobs",
        "2",
        "--quiet",
    )
    assert r.code == 0, r.err
    rows = pq.read_table(out / "metrics.parquet").to_pylist()
    assert len(rows) == 24 * 2 and all(row["status"] == "ok" for row in rows)
    assert all(row["effort_l2_Nm"] is not None for row in rows)
    report = (out / "report.md").read_text()
    assert "## Real sessions and their twins" in report
    section = report.split("## Real sessions and their twins")[1]
    lines = [ln for ln in section.splitlines() if ln.startswith("| corl2017-p0")]
    assert len(lines) == 24  # every session once, with its recorded learner


def test_twins_bad_input(
    twins: Path, corl_small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    r = run_cli(
        capsys,
        "evaluate",
        str(corl_small),
        "--mode",
        "replay",
        "--twins",
        str(twins),
        "--out",
        str(tmp_path / "a"),
    )
    assert r.code == 2 and "--twins applies to --mode closed-loop only" in r.err
    doc = json.loads(twins.read_text())
    del doc["twins"]["corl2017-p02"]
    partial = tmp_path / "partial.json"
    partial.write_text(json.dumps(doc))
    shutil.copytree(twins.parent / "twins", tmp_path / "twins")
    r = run_cli(
        capsys,
        "evaluate",
        str(corl_small),
        "--mode",
        "closed-loop",
        "--twins",
        str(partial),
        "--out",
        str(tmp_path / "b"),
    )
    assert r.code == 2 and "no twin of participant 'corl2017-p02'" in r.err, r.err
    r = run_cli(
        capsys, "evaluate", str(corl_small), "--mode", "closed-loop", "--out", str(tmp_path / "c")
    )
    assert r.code == 2 and len(r.err.strip().splitlines()) == 1


def test_check_a_parameter_file_on_a_study(
    calibrated: Path, corl_small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "check"
    r = run_cli(
        capsys,
        "calibrate",
        str(corl_small),
        "--human-params",
        str(calibrated / "human_params.json"),
        "--tasks",
        "cup",
        "--participants",
        "2",
        "--out",
        str(out),
        "--quiet",
    )
    assert r.code == 0, r.err
    text = (out / "report.md").read_text()
    assert text.startswith("# Check of") and "| cup | effort_l2_Nm | A/B |" in text
    assert "cup" in r.out and "A/B" in r.out
    # realism of every condition, the simulated longest path next to the real one
    rows = [ln for ln in text.splitlines() if ln.startswith(("| cup | A | ", "| cup | B | "))]
    assert len([ln for ln in rows if " / " in ln.split("|")[3]]) == 2, text
    assert r.out.count("realism") == 2
