"""`phri view DATASET --campaign ID`: every episode of a campaign in one .rrd, end to end on
the session-time axis (episode e shifted by the summed durations of the episodes before it),
with episode markers, per-episode facts and each episode's replayed θ̂; bad requests are one
line and exit status 2."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from helpers import rerun_cli, rrd_rows, run_cli, tree_bytes
from rrd_read import blueprint_values, index_types, recording_chunks, series, timeline_range_s

from phri_data.cli.main import main
from phri_data.evaluators.outputs import THETAS_FILE
from phri_data.viz.campaign import EPISODE_LOG
from phri_data.viz.timeline import TIMELINE

CAMPAIGN = "cup-map-rational-s1-0000"
EPISODES = 3
SAMPLE_S = 0.001  # one 1 kHz step


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("campaign") / "ds"
    args = ["record", "--task", "cup", "--learner", "map", "--sessions", "1"]
    args += ["--episodes", str(EPISODES), "--duration", "1", "--seed", "1"]
    assert main([*args, "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(scope="module")
def evaluation(campaign: Path) -> Path:
    out = campaign.parent / "eval"
    args = ["evaluate", str(campaign), "--learners", "map,none", "--mode", "replay"]
    assert main([*args, "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def episodes(campaign: Path) -> list[dict[str, object]]:
    """The campaign's sessions.parquet rows in episode order."""
    table = pq.read_table(campaign / "tables" / "sessions.parquet")
    rows = [r for r in table.to_pylist() if r["campaign_id"] == CAMPAIGN]
    assert [r["episode"] for r in sorted(rows, key=lambda r: r["episode"])] == [0, 1, 2]
    return sorted(rows, key=lambda r: r["episode"])


def _starts_ns(episodes: list[dict[str, object]]) -> list[int]:
    durations = [round(float(str(r["duration_s"])) * 1e9) for r in episodes]
    return [sum(durations[:e]) for e in range(len(durations))]


def _view(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    res = run_cli(capsys, "view", *args)
    return res.code, res.out, res.err


def test_campaign_runs_every_episode_on_one_axis(
    campaign: Path,
    episodes: list[dict[str, object]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    rrd = tmp_path / "c.rrd"
    before = tree_bytes(campaign)
    code, out, err = _view(capsys, str(campaign), "--campaign", CAMPAIGN, "--save", str(rrd))
    assert code == 0, err
    assert f"campaign {CAMPAIGN}: {EPISODES} episodes" in out and str(rrd) in out
    assert rerun_cli("rrd", "verify", rrd).returncode == 0
    chunks = recording_chunks(rrd)
    # one duration axis for the arm and every layer, spanning the summed episode durations
    wrong = {e: t for e, t in index_types(chunks).items() if t != {TIMELINE: pa.duration("ns")}}
    assert not wrong, wrong
    total_s = sum(float(str(r["duration_s"])) for r in episodes)
    first, last = timeline_range_s(chunks, TIMELINE)
    assert first == 0.0
    assert abs(last - total_s) <= SAMPLE_S, (last, total_s)
    assert blueprint_values(rrd, "TimePanelBlueprint:timeline") == [TIMELINE]
    # episode e's 1 kHz samples (arm and force) are its steps shifted by the earlier durations
    starts = _starts_ns(episodes)
    expected = np.concatenate(
        [
            pq.read_table(campaign / "tables" / "steps" / f"{r['session_id']}.parquet")["t_ns"]
            .to_numpy()
            .astype(np.int64)
            + start
            for r, start in zip(episodes, starts, strict=True)
        ]
    )
    t_ee, _ = series(chunks, "/ee_pose", "InstancePoses3D:translations", TIMELINE)
    t_force, _ = series(chunks, "/world/human/force", "Arrows3D:vectors", TIMELINE)
    np.testing.assert_array_equal(t_ee, expected)
    np.testing.assert_array_equal(t_force, expected)
    for start in starts:
        assert t_ee[np.searchsorted(t_ee, start)] == start  # episode e's first EE pose
    t_tf, _ = series(chunks, "/tf", "Transform3D:quaternion", TIMELINE)
    assert {int(np.searchsorted(starts, t, side="right")) - 1 for t in t_tf} == {0, 1, 2}
    # θ̂ recorded online runs on across the episodes
    t_theta, _ = series(chunks, "/plots/theta/cup/recorded", "Scalars:scalars", TIMELINE)
    assert {int(np.searchsorted(starts, t, side="right")) - 1 for t in t_theta} == {0, 1, 2}
    # a marker at each episode's start
    t_mark, text = series(chunks, EPISODE_LOG, "TextLog:text", TIMELINE)
    assert t_mark.tolist() == starts
    assert [v[0] for v in text] == [f"episode {r['episode']}: {r['session_id']}" for r in episodes]
    # the info panel: one row per episode, its start on the axis and its facts
    (doc,) = [
        c.to_record_batch().column("TextDocument:text").to_pylist()[0][0]
        for c in chunks
        if c.entity_path == "/session/info"
    ]
    assert doc.startswith(f"# Campaign `{CAMPAIGN}`")
    for r, start in zip(episodes, starts, strict=True):
        row = f"| {r['episode']} | `{r['session_id']}` | {start / 1e9:.3f} | "
        assert row in doc
        assert f"{float(str(r['duration_s'])):.3f} | {r['n_corrections']} |" in doc
    assert tree_bytes(campaign) == before


def test_campaign_evaluation_overlays_every_episode(
    campaign: Path,
    evaluation: Path,
    episodes: list[dict[str, object]],
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    rrd = tmp_path / "e.rrd"
    args = [str(campaign), "--campaign", CAMPAIGN, "--evaluation", str(evaluation)]
    code, out, err = _view(capsys, *args, "--save", str(rrd))
    assert code == 0, err
    assert "map (replay)" in out
    thetas = pq.read_table(evaluation / THETAS_FILE)
    expected_t, expected_cup = [], []
    for r, start in zip(episodes, _starts_ns(episodes), strict=True):
        mine = thetas.filter(
            pc.and_(
                pc.equal(thetas["session_id"], r["session_id"]), pc.equal(thetas["learner"], "map")
            )
        )
        expected_t.append(np.round(mine["t_s"].to_numpy() * 1e9).astype(np.int64) + start)
        expected_cup += [row[1] for row in mine["theta"].to_pylist()]
    t, values = series(recording_chunks(rrd), "/plots/theta/cup/map", "Scalars:scalars", TIMELINE)
    np.testing.assert_array_equal(t, np.sort(np.concatenate(expected_t), kind="stable"))
    np.testing.assert_allclose([v[0] for v in values], expected_cup)
    assert rrd_rows(rrd)[("/plots/theta/cup/true", "Scalars:scalars")] >= 2 * EPISODES


def test_a_dataset_of_episodes_hints_at_campaign(
    campaign: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, _, err = _view(capsys, str(campaign), "--save", str(tmp_path / "x.rrd"))
    assert code == 2
    assert "pass --session ID" in err and f"or --campaign ID ({CAMPAIGN})" in err


@pytest.fixture(scope="module")
def lone(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("lone") / "ds"
    args = ["record", "--task", "cup", "--learner", "map", "--sessions", "1"]
    assert main([*args, "--duration", "1", "--seed", "0", "--out", str(out), "--quiet"]) == 0
    return out


@pytest.mark.parametrize("case", ["both", "unknown", "no-campaigns", "mcap-file", "missing"])
def test_bad_campaign_request_is_one_line_and_exit_2(
    case: str, campaign: Path, lone: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    if case == "both":
        args = [str(campaign), "--campaign", CAMPAIGN, "--session", f"{CAMPAIGN}-e000"]
        said = f"--session '{CAMPAIGN}-e000' and --campaign '{CAMPAIGN}'"
    elif case == "unknown":
        args = [str(campaign), "--campaign", "nope"]
        said = f"no campaign 'nope'; pass --campaign ID ({CAMPAIGN})"
    elif case == "no-campaigns":
        args = [str(lone), "--campaign", CAMPAIGN]
        said = "no session of this dataset is part of a campaign"
    elif case == "mcap-file":
        args = [str(campaign / "sessions" / f"{CAMPAIGN}-e000.mcap"), "--campaign", CAMPAIGN]
        said = "--campaign applies to a dataset folder"
    else:
        args = [str(tmp_path / "nowhere"), "--campaign", CAMPAIGN]
        said = "no such file or dataset folder"
    rrd = tmp_path / "x.rrd"
    code, _, err = _view(capsys, *args, "--save", str(rrd))
    assert code == 2
    assert err.startswith("phri: error: ") and err.count("\n") == 1, err
    assert said in err, err
    assert not rrd.exists()
