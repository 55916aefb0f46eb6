"""Package versions in dataset.json and evaluation.json: written, shown, kept, compared."""

from __future__ import annotations

import json
import platform
import shutil
from pathlib import Path
from typing import Any

import pytest
from bad_corpus import edit_manifest

from phri_data.cli.main import main
from phri_data.datasets.info import dataset_info, info_lines
from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.datasets.merge import merge_datasets, split_dataset
from phri_data.datasets.reader import open_dataset
from phri_data.errors import DatasetError
from phri_data.provenance import (
    PACKAGES,
    combine,
    current_provenance,
    describe,
    provenance_problem,
    version_difference,
)
from phri_data.store.manifest import read_manifest

OLD_NUMPY = {"python": "3.11.0", "packages": {**current_provenance()["packages"], "numpy": "1.0.0"}}
"""The running install's entry with another numpy (as if recorded elsewhere)."""


def _copy(src: Path, dst: Path, provenance: Any = "keep") -> Path:
    """A copy of ``src``; ``provenance`` replaces the field (None: a 1.0 manifest without it)."""
    shutil.copytree(src, dst)
    if provenance == "keep":
        return dst

    def edit(obj: dict[str, Any]) -> None:
        obj.pop("provenance")
        if provenance is None:
            obj["format_version"] = "1.0.0"
        else:
            obj["provenance"] = provenance

    edit_manifest(dst, edit)
    return dst


def _provenance(root: Path) -> Any:
    return json.loads((root / "dataset.json").read_text()).get("provenance")


def test_record_writes_the_running_versions_and_nothing_else(small: Path) -> None:
    recorded = _provenance(small)
    assert recorded == current_provenance()
    assert set(recorded) == {"python", "packages"}
    assert tuple(sorted(recorded["packages"])) == PACKAGES
    assert recorded["python"] == platform.python_version()
    assert all(isinstance(v, str) for v in recorded["packages"].values())  # all installed here
    assert read_manifest(small).provenance == recorded


def test_info_shows_the_versions(small: Path) -> None:
    lines = info_lines(dataset_info(small))
    versions = next(line for line in lines if line.startswith("versions"))
    packages = current_provenance()["packages"]
    assert f"mujoco {packages['mujoco']}" in versions and f"pin {packages['pin']}" in versions
    assert f"python {platform.python_version()}" in versions


def test_a_format_1_0_dataset_without_versions_is_read(small: Path, tmp_path: Path) -> None:
    old = _copy(small, tmp_path / "old", provenance=None)
    assert open_dataset(old).manifest.provenance is None
    info = dataset_info(old)
    assert info.format_version == "1.0.0" and info.provenance is None
    assert "not recorded" in describe(info.provenance)
    assert verify_dataset(old).ok
    repair_dataset(old)  # rewrites the format version only: it cannot know the versions
    assert _provenance(old) is None and verify_dataset(old).ok


def test_a_malformed_field_is_refused_by_readers_and_reported_by_verify(
    small: Path, tmp_path: Path
) -> None:
    bad = _copy(small, tmp_path / "bad", provenance={"python": 3, "packages": {}})
    with pytest.raises(DatasetError, match=r"provenance.*python = 3"):
        read_manifest(bad)
    problems = [str(p) for p in verify_dataset(bad).problems]
    assert problems == ["dataset.json: field 'provenance' python = 3 is not a version string "
                        "(dropped)"]  # fmt: skip


def test_merge_of_equal_versions_records_them_once(
    small: Path, mapped: Path, tmp_path: Path
) -> None:
    result = merge_datasets([small, mapped], tmp_path / "merged")
    assert result.warning is None
    assert _provenance(tmp_path / "merged") == current_provenance()


def test_merge_of_different_versions_warns_in_one_line_and_lists_both(
    small: Path, mapped: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    other = _copy(mapped, tmp_path / "other", provenance=OLD_NUMPY)
    out = tmp_path / "merged"
    assert main(["dataset", "merge", str(small), str(other), "--out", str(out), "--quiet"]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("warning: inputs made with different package")
    numpy = current_provenance()["packages"]["numpy"]
    assert f"numpy {numpy} ({small}), 1.0.0 ({other})" in err[0]
    assert f"python {platform.python_version()} ({small}), 3.11.0 ({other})" in err[0]
    assert "scipy" not in err[0]
    assert _provenance(out) == [current_provenance(), OLD_NUMPY]
    assert verify_dataset(out).ok
    assert "mixed: " in describe(read_manifest(out).provenance)


def test_merge_with_a_format_1_0_input_says_its_versions_are_unknown(
    small: Path, mapped: Path, tmp_path: Path
) -> None:
    old = _copy(mapped, tmp_path / "old", provenance=None)
    result = merge_datasets([small, old], tmp_path / "merged")
    assert result.warning == f"inputs' package versions unknown: no versions recorded in {old}"
    assert _provenance(tmp_path / "merged") == [current_provenance(), None]


def test_split_keeps_the_source_versions(small: Path, tmp_path: Path) -> None:
    src = _copy(small, tmp_path / "src", provenance=[OLD_NUMPY, None])
    for part in split_dataset(src, "learner", tmp_path / "parts"):
        assert _provenance(part.path) == [OLD_NUMPY, None]


def test_repair_keeps_the_recorded_versions(small: Path, tmp_path: Path) -> None:
    ds = _copy(small, tmp_path / "ds", provenance=OLD_NUMPY)
    (ds / "tables" / "corrections.parquet").unlink()
    repair_dataset(ds)
    assert verify_dataset(ds).ok and _provenance(ds) == OLD_NUMPY


def test_repair_without_a_manifest_writes_the_running_versions(small: Path, tmp_path: Path) -> None:
    ds = _copy(small, tmp_path / "ds", provenance=OLD_NUMPY)
    (ds / "dataset.json").unlink()
    repair_dataset(ds)
    assert verify_dataset(ds).ok and _provenance(ds) == current_provenance()


def test_evaluation_json_records_its_own_and_the_dataset_versions(
    mapped: Path, tmp_path: Path
) -> None:
    old = _copy(mapped, tmp_path / "ds", provenance=OLD_NUMPY)
    out = tmp_path / "eval"
    args = ["evaluate", str(old), "--learners", "none", "--mode", "replay", "--out", str(out)]
    assert main([*args, "--quiet"]) == 0
    marker = json.loads((out / "evaluation.json").read_text())
    assert marker["provenance"] == current_provenance()
    assert marker["dataset"]["provenance"] == OLD_NUMPY


def test_import_writes_the_running_versions(shared_datasets: Path, tmp_path: Path) -> None:
    out = tmp_path / "corl"
    folder = shared_datasets / "iact_corl2017"
    args = ["import", "iact-corl2017", str(folder), "--out", str(out)]
    assert main([*args, "--only", "corl2017-p01-cup-A1", "--quiet"]) == 0
    assert _provenance(out) == current_provenance()


def test_combine_and_difference_of_entries() -> None:
    cur = current_provenance()
    assert combine([cur, cur]) == cur and combine([None, None]) is None
    assert combine([cur, [OLD_NUMPY, cur], None]) == [cur, OLD_NUMPY, None]
    assert version_difference([cur, cur], ["a", "b"]) is None
    line = version_difference([[cur, OLD_NUMPY], cur], ["a", "b"])
    assert line is not None and "numpy " in line and "(a)" in line and "\n" not in line
    assert provenance_problem([]) == "is an empty list"
    assert provenance_problem([cur, None]) is None
    assert provenance_problem({"python": "3", "packages": {"x": 1}}) is not None
