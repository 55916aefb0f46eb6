"""`phri record --profile`: a study robot's planner in simulation, stored with the session and
used again by closed-loop evaluation."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
from helpers import run_cli

from phri_data.datasets.reader import parse_session_config
from phri_data.recorders.config import SessionConfig
from phri_data.tasks import TASKS

ARGS = ["record", "--task", "cup", "--learner", "map", "--sessions", "2", "--seed", "1"]


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("profile") / "ds"
    code = run_cli_plain([*ARGS, "--profile", "corl2017", "--out", str(out), "--quiet"])
    assert code == 0
    return out


def run_cli_plain(args: list[str]) -> int:
    from phri_data.cli.main import main

    return main(args)


def test_the_profile_is_stored_and_the_study_planner_runs(recorded: Path) -> None:
    sessions = pq.read_table(recorded / "tables" / "sessions.parquet").to_pylist()
    assert [json.loads(r["config_json"])["profile"] for r in sessions] == ["corl2017"] * 2
    plans = pq.read_table(recorded / "tables" / "plans.parquet").to_pylist()
    replans = [p for p in plans if p["kind"] == "planned" and p["t_ns"] > 0]
    assert replans, "map made no replan"
    start = np.asarray(TASKS.get("cup").start_q_rad)
    for plan in replans:
        # the study robot replanned from its fixed start at t = 0, 4 knots upsampled to 31
        assert plan["waypoint_t_ns"][0] == 0 and len(plan["waypoint_t_ns"]) == 31
        waypoints = np.asarray(plan["waypoints_rad"])
        np.testing.assert_allclose(waypoints[0], start, atol=1e-12)
        inside = [i for i in range(29) if (i + 1) % 10 != 0]
        np.testing.assert_allclose(np.diff(waypoints, 2, axis=0)[inside], 0.0, atol=1e-9)


def test_closed_loop_re_simulates_under_the_recorded_profile(
    recorded: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    result = run_cli(
        capsys, "evaluate", str(recorded), "--learners", "map", "--mode", "closed-loop",
        "--out", str(out), "--quiet",
    )  # fmt: skip
    assert result.code == 0, result.err
    recorded_rows = pq.read_table(recorded / "tables" / "sessions.parquet").to_pylist()
    metrics = pq.read_table(out / "metrics.parquet").to_pylist()
    assert [m["effort_l2_Nm"] for m in metrics] == [r["effort_l2_Nm"] for r in recorded_rows]


def test_a_config_without_profile_is_a_dense_session() -> None:
    """Sessions recorded before format 1.2.0 have no profile key: they ran under dense."""
    config = SessionConfig("s", 0, "cup", "map", "rational", 0)
    old = config.to_dict()
    del old["profile"]
    parsed = parse_session_config(json.dumps(old), "sessions.parquet", "s")
    assert parsed.profile == "dense" and parsed == config
