"""A small recorded dataset shared by the evaluator tests (never modified by them: tests that
corrupt a dataset work on a copy)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from phri_data.recorders.config import RecordConfig
from phri_data.recorders.record import record_dataset

# The evaluation mechanics run on the stiff `impedance` arm, whose short sessions these seeds
# were chosen for (the study arm's are covered by tests/e2e/test_record_arm.py and the
# scientific check).
SMALL_CONFIGS = (
    # 6 s of table with map and seed 4: the online learner moved θ̂ (tests/learners)
    RecordConfig(
        task="table",
        learner="map",
        human="rational",
        sessions=1,
        seed=4,
        duration_s=6.0,
        arm="impedance",
    ),
    RecordConfig(
        task="cup",
        learner="none",
        human="rational",
        sessions=2,
        seed=1,
        duration_s=3.0,
        arm="impedance",
    ),
    RecordConfig(
        task="transport", learner="none", human="rational", sessions=1, seed=0, duration_s=2.0
    ),
)


@pytest.fixture(scope="session")
def small_dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """table/map (6 s), 2 x cup/none (3 s), transport/none (2 s)."""
    out = tmp_path_factory.mktemp("small") / "dataset"
    record_dataset(list(SMALL_CONFIGS), out, jobs=2, name="small")
    return out


@pytest.fixture
def dataset_copy(small_dataset: Path, tmp_path: Path) -> Path:
    """A private copy of the small dataset that a test may corrupt, without the MCAP files
    (evaluation reads only dataset.json and the Parquet tables)."""
    target = tmp_path / "copy"
    shutil.copytree(small_dataset, target, ignore=shutil.ignore_patterns("*.mcap"))
    return target
