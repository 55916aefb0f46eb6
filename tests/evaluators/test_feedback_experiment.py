"""`phri experiment`: every condition on the same simulated participants, regret against the
number of feedback events, the outputs read back (Parquet by DuckDB), bad input exit 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import duckdb
import numpy as np
import pytest

from phri_data.evaluators.feedback_experiment import _estimates_after, per_event_rows
from phri_data.store.manifest import sha256_file

pytestmark = pytest.mark.xdist_group("feedback_experiment")

QUERIES = 4


def _phri(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "phri_data.cli.main", *args], capture_output=True, text=True
    )


@pytest.fixture(scope="module")
def experiment(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("experiment") / "fb"
    args = ["--tasks", "cup", "--participants", "2", "--queries", str(QUERIES)]
    done = _phri("experiment", *args, "--max-events", "4", "--quiet", "--out", str(out))
    assert done.returncode == 0, done.stderr
    return out


def _query(sql: str, path: Path) -> list[tuple[object, ...]]:
    """Rows of `sql` over the Parquet file `path`, on a connection of its own."""
    with duckdb.connect() as con:
        return con.execute(sql, [str(path)]).fetchall()


def _curves(out: Path) -> list[tuple[str, str, int, str, float]]:
    sql = (
        "SELECT condition, participant, events, kind, regret FROM read_parquet(?) "
        "ORDER BY condition, participant, events"
    )
    rows = _query(sql, out / "feedback_curves.parquet")
    return [(str(c), str(p), int(k), str(kind), float(r)) for c, p, k, kind, r in rows]


def test_every_condition_meets_the_same_participants(experiment: Path) -> None:
    rows = _curves(experiment)
    conditions = sorted({r[0] for r in rows})
    assert len(conditions) == 7
    for condition in conditions:
        mine = [r for r in rows if r[0] == condition]
        assert sorted({r[1] for r in mine}) == ["corl2017-s0-p0000", "corl2017-s0-p0001"]
        assert [r[2] for r in mine] == [0, 1, 2, 3, 4] * 2  # carried forward to --max-events
    start = {r[4] for r in rows if r[2] == 0}  # before any feedback: θ0's plan, for everyone
    assert len(start) == 1 and start.pop() > 1.0


def test_feedback_lowers_regret(experiment: Path) -> None:
    rows = _curves(experiment)

    def mean_regret(condition: str, events: int) -> float:
        return float(np.mean([r[4] for r in rows if r[0] == condition and r[2] == events]))

    before = mean_regret("map: corrections", 0)
    assert mean_regret("map: corrections", 4) < 0.5 * before
    assert mean_regret("rrc: corrections", 4) < 0.5 * before
    assert mean_regret("rrc: comparisons (active)", QUERIES) < 0.8 * before
    kinds = {r[3] for r in rows if r[0] == "rrc: comparisons (active)" and r[2] > 0}
    assert kinds <= {"comparison", ""}


def test_outputs_and_their_hashes(experiment: Path) -> None:
    facts = json.loads((experiment / "experiment.json").read_text())
    assert facts["participants"] == 2 and facts["tasks"] == ["cup"] and facts["queries"] == QUERIES
    assert facts["human"] == "corl2017" and facts["duration_s"] is None
    assert len(facts["conditions"]) == 7
    for rel, digest in facts["files"].items():
        assert sha256_file(experiment / rel) == digest
    report = (experiment / "report.md").read_text()
    assert "rrc: comparisons (active)" in report and "plots/feedback_cup.png" in report
    assert (experiment / "plots" / "feedback_cup.png").stat().st_size > 10_000
    summary = _query(
        "SELECT count(*) FROM read_parquet(?) WHERE score = 'regret'",
        experiment / "feedback_summary.parquet",
    )
    assert summary == [(7 * 5,)]


def test_a_second_run_refuses_the_folder_unless_overwrite(experiment: Path) -> None:
    done = _phri("experiment", "--tasks", "cup", "--out", str(experiment))
    assert done.returncode == 2
    assert done.stderr.count("\n") == 1 and "--overwrite" in done.stderr


@pytest.mark.parametrize(
    ("args", "named"),
    [
        (["--tasks", "cupp"], "cupp"),
        (["--tasks", "transport"], "transport"),
        (["--tasks", ","], "--tasks"),
        (["--tasks", "cup,cup"], "more than once"),
        (["--participants", "0"], "--participants"),
        (["--human", "nobody"], "nobody"),
        (["--max-events", "0"], "--max-events"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path: Path, args: list[str], named: str) -> None:
    done = _phri("experiment", *args, "--quiet", "--out", str(tmp_path / "out"))
    assert done.returncode == 2, done.stderr
    assert done.stderr.count("\n") == 1 and named in done.stderr
    assert not (tmp_path / "out").exists()


def test_estimates_are_the_ones_in_force_before_each_event() -> None:
    theta = [np.array([1.0, 0.0]), np.array([1.0, 0.3]), np.array([1.0, 0.6])]
    # θ̂ changed at 0, 2.1 s (during the first event, which started at 2.0 s) and 5.5 s
    got = _estimates_after([0, 2_100_000_000, 5_500_000_000], theta, [2_000_000_000, 5_000_000_000])
    np.testing.assert_array_equal(np.stack(got), np.stack([theta[0], theta[1], theta[2]]))


def test_a_participant_with_fewer_events_keeps_the_last_estimate() -> None:
    row = {"condition": "c", "task": "cup", "participant": "p", "t_s": 0.0, "theta_angle_rad": 0.0}
    rows = [
        {**row, "events": 0, "kind": "", "regret": 5.0},
        {**row, "events": 1, "kind": "comparison", "regret": 2.0},
    ]
    out = per_event_rows(rows, 3)
    assert [(r["events"], r["kind"], r["regret"]) for r in out] == [
        (0, "", 5.0),
        (1, "comparison", 2.0),
        (2, "", 2.0),
        (3, "", 2.0),
    ]
