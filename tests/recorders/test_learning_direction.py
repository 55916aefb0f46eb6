"""Scientific sanity check of the recorder + `map` (issue 2): on each study task, with the same
simulated participants (the calibrated ``corl2017`` human; the study robot's profile, the
default of the study tasks), `map` moves the task weight from θ0 toward θ* and lowers human
effort relative to `none` in at least 8 of 10 seeds."""

from __future__ import annotations

from pathlib import Path

import pytest

from phri_data.recorders.config import RecordConfig
from phri_data.recorders.record import record_dataset

SEEDS = 10


@pytest.mark.slow
@pytest.mark.parametrize("task", ["cup", "table", "laptop"])
def test_map_learns_toward_theta_star_and_lowers_effort(task: str, tmp_path: Path) -> None:
    configs = [
        RecordConfig(task=task, learner=lrn, human="corl2017", sessions=SEEDS, seed=7)
        for lrn in ("none", "map")
    ]
    rows = record_dataset(configs, tmp_path / task, jobs=2).rows
    none = {r["index"]: r for r in rows if r["learner"] == "none"}
    learned = {r["index"]: r for r in rows if r["learner"] == "map"}
    toward = sum(
        abs(learned[i]["theta_final"][1] - learned[i]["theta_star"][1])
        < abs(learned[i]["theta0"][1] - learned[i]["theta_star"][1])
        for i in range(SEEDS)
    )
    lower_effort = sum(learned[i]["effort_l2_Nm"] < none[i]["effort_l2_Nm"] for i in range(SEEDS))
    assert toward >= 8, f"{task}: weight moved toward θ* in {toward}/10 seeds"
    assert lower_effort >= 8, f"{task}: effort lower with map in {lower_effort}/10 seeds"
