"""End to end on the sequential task: `phri record --task tabletop --learner mcts` with advice,
the /human/advice topic read back, `phri dataset verify` and `repair` clean on it, `phri
evaluate --mode closed-loop` with learning curves, and the one-line errors (exit status 2)."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from helpers import run_cli, tree_bytes

from phri_data.cli.main import main
from phri_data.schema.advice import AdviceRecord, advice_from_json
from phri_data.store.mcapfile.scan import scan_mcap
from phri_data.viz.streams import VIEW_TOPICS, decode_streams

OPTIMUM = ["pick:mug", "place:mug", "pick:box", "place:box", "clear", "home"]
ADVISED = ("--learner-param", "feedback_probability=1", "--learner-param", "advice_accuracy=1")


@pytest.fixture(scope="module")
def campaign(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """Two episodes of one participant with a right adviser who is always heeded."""
    out = tmp_path_factory.mktemp("tabletop") / "ds"
    code = main(
        [
            "record",
            "--task",
            "tabletop",
            "--learner",
            "mcts",
            *ADVISED,
            "--episodes",
            "2",
            "--out",
            str(out),
        ]
    )
    assert code == 0
    return out


def _advice(mcap: Path) -> list[AdviceRecord]:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    with mcap.open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [
            advice_from_json(msg.data)
            for _, _, _, msg in reader.iter_decoded_messages(topics=["/human/advice"])
        ]


def test_advice_is_recorded_on_its_topic_and_read_back(campaign: Path) -> None:
    mcaps = sorted((campaign / "sessions").glob("*.mcap"))
    assert [p.stem[-4:] for p in mcaps] == ["e000", "e001"]
    for mcap in mcaps:
        records = _advice(mcap)
        assert [r.chosen for r in records] == OPTIMUM
        assert all(r.correct and r.taken and not r.late for r in records)
        events = decode_streams(scan_mcap(mcap, VIEW_TOPICS)).events
        shown = [e for _, e in events if e["kind"] == "advice"]
        assert [e["option"] for e in shown] == OPTIMUM  # the viewer's event panel lists them
    rows = pq.read_table(campaign / "tables" / "sessions.parquet").to_pylist()
    assert sorted(r["episode"] for r in rows) == [0, 1]
    assert all(r["task_cost"] <= 0.03 and -4.5 < r["episode_return"] < -3.4 for r in rows)
    config = json.loads(rows[0]["config_json"])
    assert config["learner_params"]["feedback_probability"] == "1"


def test_verify_and_repair_stay_clean_with_advice(
    campaign: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    before = tree_bytes(campaign)
    result = run_cli(capsys, "dataset", "verify", str(campaign))
    assert result.code == 0 and f"{campaign}: ok" in result.out, result.out + result.err
    result = run_cli(capsys, "dataset", "repair", str(campaign), "--quiet")
    assert result.code == 0, result.out + result.err
    assert tree_bytes(campaign) == before  # nothing to fix, nothing rewritten


def test_closed_loop_evaluation_gives_learning_curves(
    campaign: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "eval"
    result = run_cli(
        capsys,
        "evaluate",
        str(campaign),
        "--learners",
        "mcts,none",
        "--mode",
        "closed-loop",
        "--out",
        str(out),
    )
    assert result.code == 0, result.out + result.err
    curves = pq.read_table(out / "curves.parquet").to_pylist()
    returns = {
        (r["learner"], r["episode"]): r["mean"] for r in curves if r["metric"] == "episode_return"
    }
    assert set(returns) == {("mcts", 0), ("mcts", 1), ("none", 0), ("none", 1)}
    assert returns[("none", 0)] == pytest.approx(-13.0, abs=1e-6)  # stays home: 2·5 + 3
    assert returns[("mcts", 0)] > -4.5  # re-simulated with the recorded advice settings


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (
            ("--learner", "mcts", "--learner-param", "feedback_probability=2"),
            r"feedback_probability must be in \[0, 1\], got 2",
        ),
        (("--learner", "map"), "learner 'map' does not apply to sequential task 'tabletop'"),
    ],
)
def test_bad_settings_are_one_line_errors(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: tuple[str, ...], message: str
) -> None:
    result = run_cli(capsys, "record", "--task", "tabletop", *args, "--out", str(tmp_path / "x"))
    assert result.code == 2
    lines = [line for line in result.err.splitlines() if line.startswith("phri: error:")]
    assert len(lines) == 1 and re.search(message, lines[0]), result.err
    assert "Traceback" not in result.err
