"""The study figures the reports print are the real logs' (ground truth: the CoRL 2017 import)."""

from __future__ import annotations

from pathlib import Path

import duckdb
import pytest

from phri_data.evaluators.reference import STUDY_MEANS, STUDY_RATIOS
from phri_data.importers.run import import_study


@pytest.fixture(scope="module")
def corl(shared_datasets: Path, tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("corl") / "ds"
    only = [f"corl2017-p*-{t}-*" for t in STUDY_MEANS]
    import_study("iact-corl2017", shared_datasets / "iact_corl2017", out, only=only)
    return out


def test_study_means_are_the_logs_means(corl: Path) -> None:
    rows = duckdb.sql(
        "SELECT task, learner, avg(effort_l2_Nm), avg(interaction_time_s), count(*) "
        f"FROM '{corl}/tables/sessions.parquet' WHERE participant IS NOT NULL GROUP BY ALL"
    ).fetchall()
    assert len(rows) == 6
    for task, learner, effort, itime, n in rows:
        assert n == 20
        means = STUDY_MEANS[task][learner]
        assert means["effort_l2_Nm"] == pytest.approx(effort, abs=0.05)
        assert means["interaction_time_s"] == pytest.approx(itime, abs=0.005)


def test_published_ratios_agree_with_the_logs_to_the_papers_rounding() -> None:
    for task, ratios in STUDY_RATIOS.items():
        none, learned = STUDY_MEANS[task]["none"], STUDY_MEANS[task]["map"]
        for metric, published in ratios.items():
            assert none[metric] / learned[metric] == pytest.approx(published, rel=0.06), (
                task,
                metric,
            )
