"""The recorded source datasets of the tests/datasets modules, recorded once per test session.

Each is recorded with the real recorder into pytest's session temp folder on first use and
reused afterwards (tests copy it before damaging anything).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from bad_corpus import record_small

from phri_data.recorders.config import RecordConfig
from phri_data.recorders.record import record_dataset

MAP_CONFIG = RecordConfig(
    task="table", learner="map", human="rational", sessions=1, seed=4, duration_s=6.0
)
"""6 s of table with map, seed 4: the learner moved θ̂ after a correction (tests/learners)."""


def small_source(factory: pytest.TempPathFactory) -> Path:
    """2 x cup/none, 3 s, seed 0 (the bad corpus's source)."""
    path = factory.getbasetemp() / "corpus-source"
    if not (path / "dataset.json").is_file():
        record_small(path)
    return path


def map_source(factory: pytest.TempPathFactory) -> Path:
    """1 x table/map, 6 s, seed 4: corrections, replans and θ̂ changes."""
    path = factory.getbasetemp() / "map-source"
    if not (path / "dataset.json").is_file():
        record_dataset([MAP_CONFIG], path, jobs=1, name="map")
    return path
