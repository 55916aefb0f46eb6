"""The fit on real CoRL 2017 sessions: it improves on the uncalibrated human, resumes exactly,
and refuses requests it cannot fit."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from phri_data.calibration.fit import CalibrationRequest, Population, calibrate
from phri_data.calibration.journal import JOURNAL_NAME
from phri_data.calibration.loss import task_distances, total_loss
from phri_data.calibration.sessions import real_sessions, simulate
from phri_data.calibration.space import FIT_RANGES, fit_space
from phri_data.datasets.reader import open_dataset
from phri_data.errors import ConfigError


def _request(ds: Path, out: Path, **kw: object) -> CalibrationRequest:
    base = CalibrationRequest(
        dataset=ds, out=out, tasks=("cup",), participants=1, popsize=2, budget=4
    )
    return dataclasses.replace(base, **kw)  # type: ignore[arg-type]


@pytest.fixture(scope="module")
def finished(corl_small: Path, tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, object]:
    out = tmp_path_factory.mktemp("fit") / "cal"
    return out, calibrate(_request(corl_small, out, participants=2, budget=8))


def test_the_fit_beats_the_uncalibrated_human(corl_small: Path, finished: tuple) -> None:
    _, result = finished
    real = {
        "cup": [
            s.metrics for s in real_sessions(open_dataset(corl_small), condition="A", tasks=["cup"])
        ]
    }
    population = Population("rational", (), "corl2017", 0, 2, ("cup",))
    defaults = [simulate(j) for j in population.jobs({})]
    uncalibrated = total_loss(task_distances(real, {"cup": defaults}))
    assert result.loss < 0.8 * uncalibrated
    assert result.evaluations == 8
    names = [r.name for r in FIT_RANGES]
    assert list(result.values) == names
    for r in FIT_RANGES:
        assert r.low <= result.values[r.name] <= r.high


def test_a_cut_journal_resumes_to_the_same_result(
    corl_small: Path, finished: tuple, tmp_path: Path
) -> None:
    out, result = finished
    lines = (out / JOURNAL_NAME).read_bytes().splitlines(keepends=True)
    cut = tmp_path / "cal"
    cut.mkdir()
    (cut / JOURNAL_NAME).write_bytes(b"".join(lines[:4]) + lines[4][:10])  # 3 entries + torn
    again = calibrate(_request(corl_small, cut, participants=2, budget=8))
    assert again.resumed == 3
    assert again.values == result.values and again.loss == result.loss
    assert (cut / JOURNAL_NAME).read_bytes() == (out / JOURNAL_NAME).read_bytes()


def test_requests_that_cannot_be_fitted_are_refused(corl_small: Path, tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match=r"--budget 3: too small.*at least 4"):
        calibrate(_request(corl_small, tmp_path / "a", budget=3))
    with pytest.raises(ConfigError, match="--fit 'stifness'"):
        calibrate(_request(corl_small, tmp_path / "b", fit=("stifness",)))
    with pytest.raises(ConfigError, match="--participants"):
        calibrate(_request(corl_small, tmp_path / "c", participants=0))
    with pytest.raises(ConfigError, match="--profile 'nope'"):
        calibrate(_request(corl_small, tmp_path / "d", profile="nope"))
    assert not (tmp_path / "a").exists()  # nothing written for a refused request


def test_a_human_without_the_fitted_parameters_is_refused() -> None:
    with pytest.raises(ConfigError, match="has no fittable parameter"):
        fit_space(None, {"model": "plug-in", "gain": 1.0})
    with pytest.raises(ConfigError, match="at least 2 parameters"):
        fit_space(["beta"], {"model": "rational", "beta": 20.0})
