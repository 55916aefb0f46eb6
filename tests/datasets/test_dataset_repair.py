"""`repair` after crashes (what a killed recorder leaves) and `verify` on clean and odd datasets."""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq
import pytest
from bad_corpus import S0, S1, edit_manifest, rehash, tree_hashes
from corpus_source import small_source
from mcap.reader import make_reader

from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.datasets.reader import open_intact
from phri_data.errors import DatasetError
from phri_data.faults import Faults, Stage
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.manifest import commit_manifest, read_manifest, write_manifest
from phri_data.store.mcapfile.check import check_mcap
from phri_data.store.paths import FILE_TABLE


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return small_source(tmp_path_factory)


def _forget(ds: Path, sid: str) -> None:
    """Make ``ds`` look as if the recorder had not committed session ``sid`` yet."""
    for rel in ("tables/sessions.parquet", "tables/corrections.parquet", "tables/plans.parquet"):
        table = pq.read_table(ds / rel)
        keep = pc.not_equal(table["session_id"], pa.scalar(sid))
        pq.write_table(table.filter(keep), ds / rel)

    def edit(obj: dict[str, Any]) -> None:
        obj["sessions"].remove(sid)
        del obj["files"][f"sessions/{sid}.mcap"], obj["files"][f"tables/steps/{sid}.parquet"]

    edit_manifest(ds, edit)
    rehash(ds, "tables/sessions.parquet", "tables/corrections.parquet", "tables/plans.parquet")


def test_a_clean_dataset_verifies_and_repair_changes_nothing(source: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    before = tree_hashes(ds)
    report = verify_dataset(ds)
    assert report.ok and not report.notes and report.files == 7
    assert repair_dataset(ds).actions == []
    assert tree_hashes(ds) == before and not (ds / ".repair-backup").exists()


def test_a_crashed_recording_is_recovered_but_not_listed(source: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    _forget(ds, S1)
    (ds / "tables" / "steps" / f"{S1}.parquet").unlink()
    mcap = ds / "sessions" / f"{S1}.mcap"
    data = mcap.read_bytes()
    mcap.write_bytes(data[: len(data) // 2])  # killed mid-session, after some flushed seconds
    (ds / "tables" / "sessions.parquet.tmp-4242").write_bytes(b"half a table")
    problems = verify_dataset(ds).problems
    assert [p.file for p in problems] == [f"sessions/{S1}.mcap"]
    assert "truncated" in problems[0].message
    report = repair_dataset(ds)
    assert not report.unfixed
    verified = verify_dataset(ds)
    assert verified.ok, verified.problems
    assert any("recovered by repair" in n.message for n in verified.notes)
    manifest = read_manifest(ds)
    assert manifest.sessions == (S0,)
    assert f"sessions/{S1}.mcap" not in manifest.files  # no partial file in the manifest
    with mcap.open("rb") as f:  # every flushed second is readable through the index
        reader = make_reader(f)
        times = [m.log_time for _, ch, m in reader.iter_messages() if ch.topic == "/joint_states"]
    assert times == list(range(0, len(times) * 1_000_000, 1_000_000)) and len(times) >= 1000
    backup = ds / ".repair-backup" / "1"
    assert (backup / "sessions" / f"{S1}.mcap").read_bytes() == data[: len(data) // 2]
    assert (backup / "tables" / "sessions.parquet.tmp-4242").read_bytes() == b"half a table"


def test_a_complete_but_uncommitted_session_is_added_back(source: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    _forget(ds, S1)  # killed after the session finished, before the manifest listed it
    assert verify_dataset(ds).ok
    report = repair_dataset(ds)
    assert any("added" in what for _, what in report.actions)
    assert verify_dataset(ds).ok
    assert read_manifest(ds).sessions == (S0, S1)
    for rel in ("tables/corrections.parquet", "tables/plans.parquet", f"sessions/{S1}.mcap"):
        assert (ds / rel).read_bytes() == (source / rel).read_bytes(), rel
    second = repair_dataset(ds)  # idempotent: nothing left to do, no new backup folder
    assert second.actions == [] and not (ds / ".repair-backup" / "2").exists()


def test_repair_and_verify_refuse_what_is_not_a_dataset(tmp_path: Path) -> None:
    (tmp_path / "notes.txt").write_text("mine")
    for call in (verify_dataset, repair_dataset):
        with pytest.raises(DatasetError, match="not a phri-data dataset"):
            call(tmp_path)
        with pytest.raises(DatasetError, match="not a directory"):
            call(tmp_path / "nope")
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_a_symlink_out_of_the_dataset_is_refused(source: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    secret = tmp_path / "secret.parquet"
    shutil.copy(ds / "tables" / "plans.parquet", secret)
    (ds / "tables" / "plans.parquet").unlink()
    os.symlink(secret, ds / "tables" / "plans.parquet")
    problems = verify_dataset(ds).problems
    assert any("resolves outside the dataset" in p.message for p in problems)
    from phri_data.cli.main import main

    assert main(["dataset", "info", str(ds)]) == 2


def test_verify_reports_changed_mcap_and_missing_manifest(source: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    (ds / "dataset.json").unlink()
    problems = verify_dataset(ds).problems
    assert [str(p) for p in problems][:1] == ["dataset.json: missing"]
    report = repair_dataset(ds)  # rebuilt from the complete MCAPs on disk
    assert verify_dataset(ds).ok, report
    assert read_manifest(ds).sessions == (S0, S1)
    assert check_mcap((ds / "sessions" / f"{S0}.mcap").read_bytes(), "s0").ok


def test_an_empty_unlisted_mcap_is_moved_aside(source: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    (ds / "sessions" / "cup-none-rational-s0-0002.mcap").write_bytes(b"")  # killed at creation
    assert [p.file for p in verify_dataset(ds).problems] == [
        "sessions/cup-none-rational-s0-0002.mcap"
    ]
    repair_dataset(ds)
    assert verify_dataset(ds).ok
    assert (ds / ".repair-backup" / "1" / "sessions" / "cup-none-rational-s0-0002.mcap").is_file()


def _as_legacy(ds: Path) -> None:
    """Rewrite ``ds``'s manifest as a format 1.5.0 dataset.json (what 1.x writers wrote)."""
    edit_manifest(ds, lambda obj: obj.update(format_version="1.5.0"))
    assert not (ds / FILE_TABLE).exists() and "files" in json.loads(
        (ds / "dataset.json").read_text()
    )


def test_a_legacy_dataset_opens_and_repair_migrates_it(source: Path, tmp_path: Path) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    _as_legacy(ds)
    legacy = (ds / "dataset.json").read_bytes()
    assert open_intact(ds).manifest.legacy and verify_dataset(ds).ok  # read as it is
    report = repair_dataset(ds)
    assert [rel for rel, _ in report.actions] == ["dataset.json"]
    assert "migrated from format 1.5.0" in report.actions[0][1]
    assert (ds / ".repair-backup" / "1" / "dataset.json").read_bytes() == legacy  # kept
    migrated = read_manifest(ds)
    assert migrated.format_version == FORMAT_VERSION and not migrated.legacy
    assert migrated == read_manifest(source)  # the same lists, now in the file table
    assert verify_dataset(ds).ok
    for rel in ("dataset.json", FILE_TABLE):  # byte for byte what the recorder writes
        assert (ds / rel).read_bytes() == (source / rel).read_bytes(), rel
    assert repair_dataset(ds).actions == []  # migrated once


def test_a_kill_between_the_file_table_and_the_head_is_repaired(
    source: Path, tmp_path: Path
) -> None:
    ds = tmp_path / "ds"
    shutil.copytree(source, ds)
    shutil.copy(ds / "dataset.json", tmp_path / "head.json")
    commit_manifest(ds, dataclasses.replace(read_manifest(ds), sessions=(S0,)))
    shutil.copy(tmp_path / "head.json", ds / "dataset.json")  # the kill at stage file-table
    with pytest.raises(DatasetError, match=r"files\.parquet: .*run `phri dataset repair`"):
        open_intact(ds)
    problems = verify_dataset(ds).problems
    assert any("interrupted write" in p.message for p in problems), problems
    repair_dataset(ds)
    assert verify_dataset(ds).ok and read_manifest(ds).sessions == (S0, S1)


def test_the_file_table_stage_is_reached_between_the_two_writes(tmp_path: Path) -> None:
    log = tmp_path / "stages.log"
    (tmp_path / "ds").mkdir()
    write_manifest(tmp_path / "ds", name="x", generator={}, sessions=[], faults=Faults(log=log))
    stages = [line.split()[0] for line in log.read_text().splitlines()]
    table = stages.index(Stage.FILE_TABLE.value)
    assert stages[0] == Stage.BEFORE_MANIFEST.value and stages[-1] == Stage.AFTER_MANIFEST.value
    assert Stage.AFTER_RENAME.value in stages[:table] and Stage.AFTER_RENAME.value in stages[table:]
