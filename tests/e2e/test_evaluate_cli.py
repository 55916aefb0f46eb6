"""`phri evaluate` end to end: outputs, where it wrote, and every bad-input case (exit 2)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from helpers import run_cli, run_script, tree_bytes

from phri_data.cli.main import main
from phri_data.metrics import KEY_COLUMNS, METRIC_COLUMNS
from phri_data.schema.records import FORMAT_VERSION

SESSIONS = ["cup-none-rational-s2-0000", "cup-none-rational-s2-0001"]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("cli") / "ds"
    args = ["record", "--task", "cup", "--learner", "none", "--sessions", "2", "--seed", "2"]
    # the stiff impedance arm, whose 3 s sessions with this seed have corrections to evaluate
    args += ["--arm", "impedance"]
    assert main([*args, "--duration", "3", "--jobs", "2", "--quiet", "--out", str(out)]) == 0
    return out


@pytest.fixture
def copy(dataset: Path, tmp_path: Path) -> Path:
    target = tmp_path / "copy"
    shutil.copytree(dataset, target, ignore=shutil.ignore_patterns("*.mcap"))
    return target


def _nan_forces(dataset: Path, session_id: str) -> None:
    """Put a NaN into one force sample, written with pyarrow (the package refuses to)."""
    path = dataset / "tables" / "steps" / f"{session_id}.parquet"
    table = pq.read_table(path)
    col = table.column("wrench_ee_N").combine_chunks()
    flat = np.array(col.flatten().to_numpy(), dtype=np.float64, copy=True)
    flat[6 * 500 + 2] = np.nan
    new = pa.FixedSizeListArray.from_arrays(pa.array(flat), 6)
    pq.write_table(
        table.set_column(table.column_names.index("wrench_ee_N"), "wrench_ee_N", new), path
    )


def _evaluate(capsys: object, dataset: Path, out: Path, *extra: str) -> tuple[int, str, str]:
    r = run_cli(capsys, "evaluate", str(dataset), "--out", str(out), "--quiet", *extra)
    return r.code, r.out, r.err


def test_closed_loop_evaluation_writes_every_output_and_says_where(
    capsys: pytest.CaptureFixture[str], dataset: Path, tmp_path: Path
) -> None:
    before = tree_bytes(dataset)
    out = tmp_path / "eval"
    code, stdout, stderr = _evaluate(
        capsys, dataset, out, "--learners", "map,none", "--mode", "closed-loop", "--jobs", "2"
    )
    assert code == 0, stderr
    assert f"wrote 9 files to {out}" in stdout and str(out / "report.md") in stdout
    metrics = pq.read_table(out / "metrics.parquet")
    assert metrics.column_names == [*KEY_COLUMNS, "status", *METRIC_COLUMNS]
    assert metrics.num_rows == 4
    assert set(json.loads((out / "evaluation.json").read_text())["files"]) == {
        "metrics.parquet",
        "thetas.parquet",
        "summary.parquet",
        "report.md",
        "plots/effort_l2_Nm.png",
        "plots/interaction_time_s.png",
        "plots/regret.png",
        "plots/theta_cup.png",
    }
    assert "Comparison with Bajcsy et al., CoRL 2017" in (out / "report.md").read_text()
    assert tree_bytes(dataset) == before


def test_help_shows_a_real_example(capsys: pytest.CaptureFixture[str]) -> None:
    r = run_cli(capsys, "evaluate", "--help")
    assert r.code == 0
    assert "phri evaluate runs/cup --learners map,none --mode closed-loop" in r.out


def _assert_one_line_error(code: int, stderr: str, *needles: str) -> None:
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("phri: error: "), stderr
    for needle in needles:
        assert needle in lines[0], (needle, lines[0])


def test_unknown_learner(capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path) -> None:
    code, _, err = _evaluate(capsys, copy, tmp_path / "eval", "--learners", "map,magic")
    _assert_one_line_error(code, err, "unknown learner 'magic'", "valid:", "map", "none")
    assert not (tmp_path / "eval").exists()


def test_not_a_dataset(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    empty = tmp_path / "empty"
    empty.mkdir()
    code, _, err = _evaluate(capsys, empty, tmp_path / "eval")
    _assert_one_line_error(code, err, str(empty), "not a phri-data dataset", "dataset.json")
    assert not (tmp_path / "eval").exists()


def test_newer_format_version(
    capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path
) -> None:
    manifest = copy / "dataset.json"
    obj = json.loads(manifest.read_text())
    obj["format_version"] = "7.1.0"
    manifest.write_text(json.dumps(obj))
    code, _, err = _evaluate(capsys, copy, tmp_path / "eval")
    _assert_one_line_error(code, err, "dataset.json", "7.1.0", "newer", FORMAT_VERSION)
    assert not (tmp_path / "eval").exists()


def test_session_with_nan_forces(
    capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path
) -> None:
    _nan_forces(copy, SESSIONS[1])
    code, _, err = _evaluate(capsys, copy, tmp_path / "eval", "--mode", "closed-loop")
    _assert_one_line_error(code, err, f"{SESSIONS[1]}.parquet", "'wrench_ee_N'", "not finite")
    assert not (tmp_path / "eval").exists()


def test_skip_invalid_reports_the_nan_session_and_evaluates_the_other(
    capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path
) -> None:
    _nan_forces(copy, SESSIONS[1])
    out = tmp_path / "eval"
    code, stdout, err = _evaluate(capsys, copy, out, "--learners", "none", "--skip-invalid")
    assert code == 0, err
    assert f"skipped invalid session {SESSIONS[1]}" in err and "wrench_ee_N" in err
    assert "evaluated 1 sessions" in stdout
    assert SESSIONS[1] in (out / "report.md").read_text()
    ids = pq.read_table(out / "metrics.parquet").column("session_id").to_pylist()
    assert ids == [SESSIONS[0]]


@pytest.mark.parametrize("table", ["steps", "sessions"])
def test_missing_table(
    capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path, table: str
) -> None:
    path = (
        copy / "tables" / "steps" / f"{SESSIONS[0]}.parquet"
        if table == "steps"
        else copy / "tables" / "sessions.parquet"
    )
    path.unlink()
    code, _, err = _evaluate(capsys, copy, tmp_path / "eval")
    expected = "table not found" if table == "steps" else "listed in dataset.json but missing"
    _assert_one_line_error(code, err, str(path), expected)
    assert not (tmp_path / "eval").exists()


def test_non_empty_out_is_refused_and_left_alone(
    capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path
) -> None:
    out = tmp_path / "eval"
    out.mkdir()
    (out / "thesis.tex").write_text("do not touch")
    for extra in ((), ("--overwrite",)):
        code, _, err = _evaluate(capsys, copy, out, *extra)
        _assert_one_line_error(code, err, str(out))
    assert [p.name for p in out.iterdir()] == ["thesis.tex"]


def test_bad_mode_and_jobs(capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path) -> None:
    code, _, err = _evaluate(capsys, copy, tmp_path / "eval", "--mode", "offline")
    _assert_one_line_error(code, err, "--mode 'offline'", "replay", "closed-loop")
    code, _, err = _evaluate(capsys, copy, tmp_path / "eval", "--jobs", "0")
    _assert_one_line_error(code, err, "--jobs")
    assert not (tmp_path / "eval").exists()


def test_bad_profile(capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path) -> None:
    code, _, err = _evaluate(capsys, copy, tmp_path / "eval", "--profile", "nope")
    _assert_one_line_error(code, err, "--profile 'nope'", "corl2017", "dense")
    code, _, err = _evaluate(
        capsys, copy, tmp_path / "eval", "--mode", "closed-loop", "--profile", "corl2017"
    )
    _assert_one_line_error(code, err, "--profile", "replay only")
    assert not (tmp_path / "eval").exists()


def test_console_script_exit_status(tmp_path: Path) -> None:
    proc = run_script("evaluate", str(tmp_path), "--out", str(tmp_path / "eval"), timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "not a phri-data dataset" in proc.stderr


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--learners", "map,none", "--learner-param", "map.foo=1"], "does not take"),
        (["--learners", "map,none", "--learner-param", "mu=1"], "LEARNER.KEY=VALUE"),
        (["--learners", "map,none", "--learner-param", "qmdp.beta=2"], "not among --learners"),
        (["--learners", "map,none", "--combine", "action-biasing"], "needs gp-q"),
        (["--learners", "gp-q,none", "--combine", "nope"], "combine"),
    ],
)
def test_bad_learner_settings(
    capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path, extra: list[str], needle: str
) -> None:
    code, _, err = _evaluate(capsys, copy, tmp_path / "eval", "--mode", "replay", *extra)
    _assert_one_line_error(code, err, needle)
    assert not (tmp_path / "eval").exists()


def test_learner_settings_reach_the_learner(
    capsys: pytest.CaptureFixture[str], copy: Path, tmp_path: Path
) -> None:
    base = _evaluate(capsys, copy, tmp_path / "a", "--mode", "replay", "--learners", "map")
    tuned = _evaluate(
        capsys,
        copy,
        tmp_path / "b",
        "--mode",
        "replay",
        "--learners",
        "map",
        "--learner-param",
        "map.mu=0.004",
    )
    assert base[0] == 0 and tuned[0] == 0, base[2] + tuned[2]
    a = pq.read_table(tmp_path / "a" / "metrics.parquet").to_pylist()
    b = pq.read_table(tmp_path / "b" / "metrics.parquet").to_pylist()
    assert [r["weight_path"] for r in a] != [r["weight_path"] for r in b]
