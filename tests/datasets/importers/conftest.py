"""Session-scoped imports of the full study folders (each imported once per test run)."""

from __future__ import annotations

from pathlib import Path

import pytest

from phri_data.importers.run import ImportResult, import_study


@pytest.fixture(scope="session")
def corl_folder(shared_datasets: Path) -> Path:
    return shared_datasets / "iact_corl2017"


@pytest.fixture(scope="session")
def hri_folder(shared_datasets: Path) -> Path:
    folder = shared_datasets / "iact_hri2018"
    if not folder.is_dir():
        pytest.skip(f"study logs not found under {folder}")
    return folder


@pytest.fixture(scope="session")
def corl_full(corl_folder: Path, tmp_path_factory: pytest.TempPathFactory) -> ImportResult:
    return import_study("iact-corl2017", corl_folder, tmp_path_factory.mktemp("corl") / "ds")


@pytest.fixture(scope="session")
def hri_full(hri_folder: Path, tmp_path_factory: pytest.TempPathFactory) -> ImportResult:
    return import_study("iact-hri2018", hri_folder, tmp_path_factory.mktemp("hri") / "ds")
