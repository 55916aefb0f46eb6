"""Campaigns of episodes end to end: `phri record --episodes K` writes one MCAP per episode with
the campaign's columns, the learner's state carries over, and `phri evaluate` scores the
episodes in order and writes reproducible learning curves."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from helpers import run_cli

from phri_data.datasets.integrity.verify import verify_dataset

RECORD = ["record", "--task", "cup", "--learner", "map", "--sessions", "2", "--episodes", "2"]
RECORD += ["--seed", "1", "--quiet", "--jobs", "2"]


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("episodes") / "ds"
    from phri_data.cli.main import main

    assert main([*RECORD, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def curves(tmp_path_factory: pytest.TempPathFactory, campaign: Path) -> list[Path]:
    from phri_data.cli.main import main

    outs = []
    for i in range(2):
        out = tmp_path_factory.mktemp(f"curves{i}") / "eval"
        args = ["evaluate", str(campaign), "--learners", "map,none", "--mode", "closed-loop"]
        assert main([*args, "--out", str(out), "--quiet", "--jobs", "2"]) == 0
        outs.append(out)
    return outs


def _rows(ds: Path) -> dict[str, dict[str, object]]:
    return {
        r["session_id"]: r for r in pq.read_table(ds / "tables" / "sessions.parquet").to_pylist()
    }


def test_one_file_per_episode_with_the_campaign_columns(campaign: Path) -> None:
    rows = _rows(campaign)
    base = "cup-map-rational-s1-000"
    assert list(rows) == [f"{base}{i}-e00{e}" for i in range(2) for e in range(2)]
    for sid, row in rows.items():
        assert (campaign / "sessions" / f"{sid}.mcap").is_file()
        assert row["campaign_id"] == sid.removesuffix(sid[-5:])
        assert row["episode"] == int(sid[-1])
        config = json.loads(str(row["config_json"]))
        assert (config["campaign_id"], config["episode"]) == (row["campaign_id"], row["episode"])
    for i in range(2):
        first, second = rows[f"{base}{i}-e000"], rows[f"{base}{i}-e001"]
        assert first["participant"] == second["participant"]
        assert first["human_params_json"] == second["human_params_json"]
    assert verify_dataset(campaign).ok


def test_the_second_episode_starts_from_what_the_first_learnt(campaign: Path) -> None:
    rows = _rows(campaign)
    plans = pq.read_table(campaign / "tables" / "plans.parquet").to_pylist()
    first_theta = {p["session_id"]: p["theta"] for p in plans if p["t_ns"] == 0}
    learnt = 0
    for i in range(2):
        first, second = (
            rows[f"cup-map-rational-s1-000{i}-e000"],
            rows[f"cup-map-rational-s1-000{i}-e001"],
        )
        assert first_theta[str(second["session_id"])] == first["theta_final"]
        learnt += first["theta_final"] != first["theta0"]
        assert second["effort_l2_Nm"] <= first["effort_l2_Nm"]  # type: ignore[operator]
    assert learnt >= 1, "the seed must give a first episode that learns"


def test_episodes_draw_their_own_noise(campaign: Path) -> None:
    steps = campaign / "tables" / "steps"
    a = pq.read_table(steps / "cup-map-rational-s1-0000-e000.parquet").column("tau_human_Nm")
    b = pq.read_table(steps / "cup-map-rational-s1-0000-e001.parquet").column("tau_human_Nm")
    assert a.to_pylist()[:50] != b.to_pylist()[:50]


def test_closed_loop_scores_episodes_in_order_and_curves_are_reproducible(
    campaign: Path, curves: list[Path]
) -> None:
    rows = _rows(campaign)
    metrics = pq.read_table(curves[0] / "metrics.parquet").to_pylist()
    for m in metrics:
        if m["learner"] == "map":  # the recorded learner, carried the same way: exact
            assert m["effort_l2_Nm"] == rows[m["session_id"]]["effort_l2_Nm"]
            assert m["episode_return"] == rows[m["session_id"]]["episode_return"]
    table = pq.read_table(curves[0] / "curves.parquet").to_pylist()
    keys = {(r["learner"], r["metric"], r["episode"]) for r in table}
    for learner in ("map", "none"):
        for episode in (0, 1):
            assert (learner, "episode_return", episode) in keys
    assert all(r["n"] == 2 for r in table)
    for name in ("curves.parquet", "plots/curve_cup.png", "report.md"):
        assert (curves[0] / name).read_bytes() == (curves[1] / name).read_bytes(), name
    assert "## Learning over episodes" in (curves[0] / "report.md").read_text()


def test_lone_sessions_have_no_campaign(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "lone"
    args = ["record", "--task", "cup", "--learner", "none", "--duration", "0.5", "--quiet"]
    assert run_cli(capsys, *args, "--out", str(out)).code == 0
    (row,) = _rows(out).values()
    assert row["campaign_id"] is None and row["episode"] is None
    assert "campaign_id" not in json.loads(str(row["config_json"]))


@pytest.mark.parametrize("value", ["0", "1001"])
def test_a_bad_episode_count_is_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str
) -> None:
    out = tmp_path / "bad"
    result = run_cli(capsys, "record", "--task", "cup", "--episodes", value, "--out", str(out))
    assert result.code == 2
    assert result.err.strip().count("\n") == 0 and "--episodes" in result.err
    assert not out.exists()
