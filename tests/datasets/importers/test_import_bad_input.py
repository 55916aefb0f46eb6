"""Bad study folders: the error names file and line, nothing is written, nothing partial is left
under a session id; with skip_invalid the rest imports. Plus byte-determinism of an import."""

from __future__ import annotations

from pathlib import Path

import pytest
from study_files import copy_sessions

from phri_data.datasets.reader import open_dataset
from phri_data.errors import ConfigError, RegistryError
from phri_data.importers import IMPORTERS, StudyLogError
from phri_data.importers.run import import_study

STEMS = ["01A1", "01B1"]
BAD_ID = "corl2017-p00-cup-B1"


@pytest.fixture
def study(corl_folder: Path, tmp_path: Path) -> Path:
    """Two CoRL 2017 sessions (p0, cup, A1 and B1) copied to tmp_path."""
    return copy_sessions(corl_folder, tmp_path / "iact_corl2017", STEMS)


def _files_of(out: Path, session_id: str) -> list[Path]:
    return [p for p in out.rglob("*") if session_id in p.name]


def _check_skip(study: Path, out: Path) -> None:
    result = import_study("iact-corl2017", study, out, skip_invalid=True)
    assert result.session_ids == ["corl2017-p00-cup-A1"]
    assert BAD_ID in result.skipped
    assert _files_of(out, BAD_ID) == []
    assert [e.session_id for e in open_dataset(out)] == ["corl2017-p00-cup-A1"]


def test_missing_csv(study: Path, tmp_path: Path) -> None:
    (study / "tracked" / "tracked01B1.csv").unlink()
    out = tmp_path / "out"
    with pytest.raises(StudyLogError, match=r"tracked/tracked01B1.csv: file is missing"):
        import_study("iact-corl2017", study, out)
    assert not out.exists()
    _check_skip(study, out)


def test_truncated_csv(study: Path, tmp_path: Path) -> None:
    path = study / "force" / "force01B1.csv"
    data = path.read_bytes()
    path.write_bytes(data[: len(data) * 2 // 3])  # cut inside a row
    with pytest.raises(StudyLogError, match=r"force01B1.csv(:\d+)?: .*truncated"):
        import_study("iact-corl2017", study, tmp_path / "out")
    assert not (tmp_path / "out").exists()
    _check_skip(study, tmp_path / "out")


def test_non_numeric_cell_names_file_line_and_column(study: Path, tmp_path: Path) -> None:
    path = study / "tracked" / "tracked01B1.csv"
    lines = path.read_text().splitlines()
    cells = lines[3].split(",")
    cells[5] = "abc"
    lines[3] = ",".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(StudyLogError, match=r"tracked01B1.csv:4: column 5: 'abc' is not a number"):
        import_study("iact-corl2017", study, tmp_path / "out")
    _check_skip(study, tmp_path / "out")


def test_nan_cell_is_refused(study: Path, tmp_path: Path) -> None:
    path = study / "force" / "force01B1.csv"
    lines = path.read_text().splitlines()
    lines[2] = lines[2].split(",", 1)[0] + ",nan," + lines[2].split(",", 2)[2]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(StudyLogError, match=r"force01B1.csv:3: column 1: 'nan' is not finite"):
        import_study("iact-corl2017", study, tmp_path / "out")


def test_unparseable_file_name(study: Path, tmp_path: Path) -> None:
    bad = study / "force" / "forceX1B1.csv"
    bad.write_bytes((study / "force" / "force01B1.csv").read_bytes())
    with pytest.raises(StudyLogError, match=r"forceX1B1.csv: file name does not parse"):
        import_study("iact-corl2017", study, tmp_path / "out")
    result = import_study("iact-corl2017", study, tmp_path / "out", skip_invalid=True)
    assert result.session_ids == ["corl2017-p00-cup-A1", BAD_ID]
    assert any("forceX1B1.csv" in k for k in result.skipped)


def test_hri2018_double_logging_is_checked(hri_folder: Path, tmp_path: Path) -> None:
    study = copy_sessions(hri_folder, tmp_path / "iact_hri2018", ["01A1", "91A1"])
    path = study / "force" / "force01A1.csv"
    lines = path.read_text().splitlines()
    lines[1] = lines[1].split(",", 1)[0] + ",1.5," + lines[1].split(",", 2)[2]
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(StudyLogError, match=r"force01A1.csv:2: torques differ from line 1"):
        import_study("iact-hri2018", study, tmp_path / "out")
    result = import_study("iact-hri2018", study, tmp_path / "out", skip_invalid=True)
    assert result.session_ids == ["hri2018-p09-hri-table-A1"]


def test_not_a_study_folder_unknown_importer_and_empty_selection(
    study: Path, tmp_path: Path
) -> None:
    with pytest.raises(StudyLogError, match="not a study log folder"):
        import_study("iact-corl2017", tmp_path, tmp_path / "out")
    with pytest.raises(RegistryError, match="valid: iact-corl2017, iact-hri2018"):
        IMPORTERS.get("iact-corl2016")
    with pytest.raises(ConfigError, match="matches none of the 2 sessions"):
        import_study("iact-corl2017", study, tmp_path / "out", only=["nothing-*"])


def test_refuses_a_foreign_output_folder_and_overwrites_its_own(
    study: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    out.mkdir()
    (out / "mine.txt").write_text("keep")
    with pytest.raises(ConfigError, match="not empty"):
        import_study("iact-corl2017", study, out)
    with pytest.raises(ConfigError, match="not a phri-data dataset"):
        import_study("iact-corl2017", study, out, overwrite=True)
    assert (out / "mine.txt").read_text() == "keep"
    fresh = tmp_path / "fresh"
    import_study("iact-corl2017", study, fresh)
    import_study("iact-corl2017", study, fresh, overwrite=True, only=["*-A1"])
    assert [e.session_id for e in open_dataset(fresh)] == ["corl2017-p00-cup-A1"]
    assert _files_of(fresh, BAD_ID) == []


def test_same_folder_anywhere_gives_identical_bytes(
    study: Path, corl_folder: Path, tmp_path: Path
) -> None:
    moved = copy_sessions(study, tmp_path / "elsewhere" / "deeper" / "iact_corl2017", STEMS)
    a, b, c = tmp_path / "a" / "ds", tmp_path / "b" / "ds", tmp_path / "c" / "ds"
    import_study("iact-corl2017", study, a)
    import_study("iact-corl2017", moved, b)
    import_study("iact-corl2017", corl_folder, c, only=["corl2017-p00-cup-[AB]1"])
    tree = {p.relative_to(a): p.read_bytes() for p in sorted(a.rglob("*")) if p.is_file()}
    assert tree == {p.relative_to(b): p.read_bytes() for p in sorted(b.rglob("*")) if p.is_file()}
    other = {p.relative_to(c): p.read_bytes() for p in sorted(c.rglob("*")) if p.is_file()}
    assert other.keys() == tree.keys()
    # from the full folder with --only, only the manifest differs (it records the patterns)
    assert [str(k) for k in tree if tree[k] != other[k]] == ["dataset.json"]
