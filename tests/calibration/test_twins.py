"""Twins: one fit per participant, each on that participant's sessions only, resumable."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from phri_data.calibration.fit import CalibrationRequest
from phri_data.calibration.twins import TWINS_INDEX, calibrate_twins
from phri_data.errors import ConfigError
from phri_data.humans.params_file import read_twins


def _request(ds: Path, out: Path, **kw: object) -> CalibrationRequest:
    base = CalibrationRequest(
        dataset=ds, out=out, tasks=("cup",), participants=1, popsize=2, budget=4
    )
    return dataclasses.replace(base, **kw)  # type: ignore[arg-type]


def test_a_twin_per_participant_fitted_on_its_own_sessions(
    corl_small: Path, tmp_path: Path
) -> None:
    out = tmp_path / "tw"
    twins = calibrate_twins(_request(corl_small, out))
    assert [t.participant for t in twins] == ["corl2017-p00", "corl2017-p01", "corl2017-p02"]
    for t in twins:
        assert t.values["participant_spread"] == 0.0
        assert all(s.startswith(t.participant + "-cup-A") for s in t.session_ids)
        assert len(t.session_ids) == 2  # the participant's two attempts
    index = read_twins(out / TWINS_INDEX)
    assert sorted(index) == [t.participant for t in twins]
    assert index["corl2017-p01"].calibration["participant"] == "corl2017-p01"
    # a killed run: the last twin's file lost and its journal cut; the rerun rebuilds the same
    last = out / "twins" / "corl2017-p02.json"
    before = last.read_bytes()
    last.unlink()
    journal = out / "twins" / "corl2017-p02" / "journal.jsonl"
    journal.write_bytes(b"".join(journal.read_bytes().splitlines(keepends=True)[:3]))
    calibrate_twins(_request(corl_small, out))
    assert last.read_bytes() == before


def test_a_twin_has_no_spread_to_fit(corl_small: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="a twin is one person"):
        calibrate_twins(_request(corl_small, tmp_path / "x", fit=("participant_spread",)))
