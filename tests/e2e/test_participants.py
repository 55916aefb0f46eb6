"""Participants as data (format 1.3.0): imports and simulations fill participant, study,
condition and attempt, and `split --by participant` groups on them."""

from __future__ import annotations

from pathlib import Path

import pyarrow.parquet as pq
import pytest
from helpers import run_cli

from phri_data.datasets.merge import split_key
from phri_data.recorders.config import RecordConfig


def _rows(ds: Path) -> list[dict[str, object]]:
    return pq.read_table(ds / "tables" / "sessions.parquet").to_pylist()


def test_an_import_names_its_participants(corl_small: Path) -> None:
    rows = _rows(corl_small)
    assert {r["participant"] for r in rows} == {"corl2017-p00", "corl2017-p01", "corl2017-p02"}
    for r in rows:
        pp, task, cond = str(r["session_id"]).split("-")[1:4]
        assert r["participant"] == f"corl2017-{pp}" and r["task"] == task
        assert r["study"] == "corl2017"
        assert r["condition"] == cond[0] and r["attempt"] == int(cond[1:])


def test_split_by_participant_keeps_each_persons_sessions_together(
    corl_small: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "parts"
    r = run_cli(
        capsys,
        "dataset",
        "split",
        str(corl_small),
        "--by",
        "participant",
        "--out",
        str(out),
        "--quiet",
    )
    assert r.code == 0, r.err
    assert sorted(p.name for p in out.iterdir()) == ["corl2017-p00", "corl2017-p01", "corl2017-p02"]
    for part in out.iterdir():
        rows = _rows(part)
        assert {row["participant"] for row in rows} == {part.name}
        assert {row["condition"] for row in rows} == {"A", "B"}


def test_simulated_sessions_of_one_seed_and_index_meet_one_participant(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    people = {}
    for learner in ("none", "map"):
        ds = tmp_path / learner
        args = ["record", "--task", "cup", "--learner", learner, "--sessions", "2", "--seed", "5"]
        r = run_cli(capsys, *args, "--duration", "1", "--out", str(ds), "--quiet")
        assert r.code == 0, r.err
        rows = _rows(ds)
        assert [row["condition"] for row in rows] == [learner, learner]
        assert all(row["study"] is None and row["attempt"] is None for row in rows)
        people[learner] = [row["participant"] for row in rows]
    assert people["none"] == people["map"] == ["rational-s5-p0000", "rational-s5-p0001"]


def test_participant_ids_of_simulation_and_older_tables() -> None:
    from phri_data.recorders.config import simulated_participant

    cfg = RecordConfig(task="cup", learner="map", human="lazy", seed=2, sessions=1)
    assert simulated_participant(cfg.session_configs()[0]) == "lazy-s2-p0000"
    same = RecordConfig(task="cup", learner="map", human="lazy", vary_participants=False)
    assert simulated_participant(same.session_configs()[0]) == "lazy"
    tuned = RecordConfig(task="cup", learner="map", human="lazy", human_overrides={"beta": 2.0})
    other = simulated_participant(tuned.session_configs()[0])
    assert other.startswith("lazy-") and other.endswith("-s0-p0000") and other != "lazy-s0-p0000"
    # a 1.2.0 row (no participant column): the participant follows from the config
    import json

    config = cfg.session_configs()[0]
    row = {
        "session_id": config.session_id,
        "human": "lazy",
        "config_json": json.dumps(config.to_dict()),
    }
    assert split_key(row, "participant") == "lazy-s2-p0000"
    assert split_key({"participant": None, "human": "reference"}, "participant") == "reference"
