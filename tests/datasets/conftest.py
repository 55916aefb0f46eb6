"""Fixtures shared by the dataset tests: small recorded datasets, made once per module."""

from __future__ import annotations

from pathlib import Path

import pytest
from corpus_source import map_source, small_source


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """2 × cup/none, 3 s, seed 0 (`corpus_source.small_source`)."""
    return small_source(tmp_path_factory)


@pytest.fixture(scope="module")
def mapped(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """1 × table/map, 6 s, seed 4, with corrections and replans (`corpus_source.map_source`)."""
    return map_source(tmp_path_factory)
