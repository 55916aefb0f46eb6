"""examples/tutorial.py, the Python half of docs/tutorial.md, runs as a user runs it and leaves
the dataset, the evaluation and the .rrd it says it wrote."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pyarrow.parquet as pq

TUTORIAL = Path(__file__).resolve().parents[2] / "examples" / "tutorial.py"
SESSIONS = ["cup-map-rational-s2-0000", "cup-map-rational-s2-0001"]


def test_the_tutorial_script_records_evaluates_queries_and_views(tmp_path: Path) -> None:
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    result = subprocess.run(
        [sys.executable, str(TUTORIAL)],  # default OUT: ./tutorial-out
        cwd=tmp_path,
        capture_output=True,
        text=True,
        timeout=300,
        env=env,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    out = tmp_path / "tutorial-out"
    lines = result.stdout.splitlines()
    assert lines[0] == f"recorded 2 sessions into {Path('tutorial-out') / 'cup'}"

    sessions = pq.read_table(out / "cup" / "tables" / "sessions.parquet").to_pylist()
    assert [r["session_id"] for r in sessions] == SESSIONS
    assert all(r["learner"] == "map" and r["n_corrections"] >= 1 for r in sessions)
    metrics = pq.read_table(out / "cup-eval" / "metrics.parquet").to_pylist()
    assert sorted((r["session_id"], r["learner"]) for r in metrics) == [
        (s, learner) for s in SESSIONS for learner in ("map", "none")
    ]
    assert (
        lines[1] == f"evaluated 4 session x learner rows into {Path('tutorial-out') / 'cup-eval'}"
    )

    # the pandas table and the SQL mean print what the tables hold
    for r in sessions:
        assert any(
            line.split()[1:3] == [r["session_id"], str(r["n_corrections"])] for line in lines
        )
    mean_effort = sum(r["effort_l2_Nm"] for r in sessions) / 2
    assert any(line.split() == ["map", "2", f"{mean_effort:.6f}"] for line in lines), lines
    summary = pq.read_table(out / "cup-eval" / "summary.parquet").to_pylist()
    regret = {r["learner"]: r["mean"] for r in summary if r["metric"] == "final_regret"}
    for learner in ("map", "none"):
        assert [learner, f"{regret[learner]:.6f}"] in [line.split() for line in lines]

    rrd = out / "cup.rrd"
    assert rrd.read_bytes()[:4] == b"RRF2" and rrd.stat().st_size > 100_000
    assert (
        f"wrote {Path('tutorial-out') / 'cup.rrd'}: session {SESSIONS[0]}, θ̂ of " in result.stdout
    )
