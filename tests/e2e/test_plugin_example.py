"""The example plug-in package (examples/phri-plugin-example), pip-installed as a user would:
`phri` finds its learner `mine` and human `steady` through their entry points, records and
evaluates with them, and the package's own tests pass on phri_data.testing.

The package is installed into a private folder (``pip install --target``, no network, no build
isolation: setuptools comes with the test extra) that only the subprocesses see, through
PYTHONPATH; the shared virtual environment is not touched.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq
import pytest

EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "phri-plugin-example"


@pytest.fixture(scope="module")
def site(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The folder the example package is installed into (a copy of it is built, so that the
    build leaves nothing in the repository)."""
    root = tmp_path_factory.mktemp("plugin")
    source = root / "source"
    shutil.copytree(
        EXAMPLE, source, ignore=shutil.ignore_patterns("build", "*.egg-info", "__pycache__")
    )
    target = root / "site"
    pip = [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index"]
    pip += ["--no-build-isolation", "--target", str(target), str(source)]
    env = {**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"}
    result = subprocess.run(pip, capture_output=True, text=True, timeout=300, env=env, check=False)
    assert result.returncode == 0, result.stderr
    return target


def _run(site: Path, *args: str, cwd: Path | None = None) -> subprocess.CompletedProcess[str]:
    """``python ARGS`` with the installed plug-in on PYTHONPATH."""
    path = os.pathsep.join(p for p in (str(site), os.environ.get("PYTHONPATH", "")) if p)
    env = {**os.environ, "PYTHONPATH": path, "RERUN_ANALYTICS": "0"}
    return subprocess.run(
        [sys.executable, *args],
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        cwd=cwd,
        check=False,
    )


def _phri(site: Path, *args: str) -> str:
    result = _run(site, "-m", "phri_data.cli.main", *args)
    assert result.returncode == 0, f"phri {' '.join(args)}: {result.stderr}"
    return result.stdout


def test_phri_lists_records_and_evaluates_the_installed_plugins(site: Path, tmp_path: Path) -> None:
    learners = dict(line.split(maxsplit=1) for line in _phri(site, "list", "learners").splitlines())
    assert learners["mine"].startswith("MAP weight update whose step shrinks")  # its docstring
    assert "map" in learners  # the built-ins are still there
    humans = dict(line.split(maxsplit=1) for line in _phri(site, "list", "humans").splitlines())
    assert humans["steady"].startswith("Experienced and tireless")

    data, evaluation = tmp_path / "ds", tmp_path / "eval"
    # seed 2 on the stiff arm: a 3 s session with one correction to learn from
    record = ["record", "--task", "cup", "--learner", "mine", "--human", "steady"]
    record += ["--sessions", "1", "--seed", "2", "--duration", "3", "--arm", "impedance"]
    out = _phri(site, *record, "--quiet", "--out", str(data))
    assert out == f"wrote 1 sessions to {data}\n"
    (row,) = pq.read_table(data / "tables" / "sessions.parquet").to_pylist()
    assert (row["learner"], row["human"]) == ("mine", "steady")
    assert row["session_id"] == "cup-mine-steady-s2-0000" and row["n_corrections"] >= 1
    assert row["theta_final"] != row["theta0"], "mine learned nothing online"

    out = _phri(
        site, "evaluate", str(data), "--learners", "mine,map", "--quiet", "--out", str(evaluation)
    )
    assert out.startswith("evaluated 1 sessions x 2 learners (replay)")
    metrics = {r["learner"]: r for r in pq.read_table(evaluation / "metrics.parquet").to_pylist()}
    assert set(metrics) == {"mine", "map"}
    assert metrics["mine"]["status"] == "ok" and metrics["mine"]["weight_path"] > 0.0
    summary = pq.read_table(evaluation / "summary.parquet").to_pylist()
    mine = {r["metric"]: r for r in summary if r["learner"] == "mine"}
    assert mine["weight_path"]["n"] == 1
    assert mine["weight_path"]["mean"] == pytest.approx(metrics["mine"]["weight_path"])
    assert "| weight_path | mine |" in (evaluation / "report.md").read_text(encoding="utf-8")


def test_the_example_passes_its_own_tests(site: Path, tmp_path: Path) -> None:
    """The package's tests against the installed package (its laptop contract run, ~20 s
    alone, is left to the package's own full run)."""
    source = tmp_path / "source"
    shutil.copytree(EXAMPLE / "tests", source / "tests")
    shutil.copy(EXAMPLE / "pyproject.toml", source)  # its pytest settings: rootdir is here
    args = ["-m", "pytest", "-q", "-p", "no:cacheprovider", "-k", "not laptop", "tests"]
    result = _run(site, *args, cwd=source)
    assert result.returncode == 0, result.stdout + result.stderr
    counts = re.search(r"^(\d+) passed, 1 deselected", result.stdout, re.MULTILINE)
    assert counts is not None and int(counts.group(1)) >= 10, result.stdout
