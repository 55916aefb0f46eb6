"""Chunk times and message indexes that disagree with the messages inside the chunk: `verify`
names the file, chunk and values; `repair` rebuilds the file without losing a message."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest
from bad_corpus import S1, rehash
from chunk_damage import DAMAGE
from corpus_source import small_source

from phri_data.datasets.integrity.repair import repair_dataset
from phri_data.datasets.integrity.verify import verify_dataset
from phri_data.store.mcapfile.check import check_mcap
from phri_data.store.mcapfile.scan import scan_mcap

REL = f"sessions/{S1}.mcap"
EXPECT = {
    "end-time": "message_end_time",
    "start-time": "message_start_time",
    "index-time": "message index",
    "index-duplicate": "message index",
}
"""What verify's line names, per damage."""


@pytest.fixture(scope="module")
def source(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return small_source(tmp_path_factory)


def damaged(source: Path, dest: Path, kind: str) -> tuple[Path, int, int]:
    """A copy of ``source`` with damage ``kind`` in S1's MCAP, manifest rehashed (so only the
    content check can find it): (dataset, chunk offset, value written)."""
    shutil.copytree(source, dest)
    chunk, value = DAMAGE[kind](dest / REL)
    rehash(dest, REL)
    return dest, chunk, value


@pytest.mark.parametrize("kind", sorted(DAMAGE))
def test_verify_names_the_chunk_and_repair_keeps_every_message(
    source: Path, tmp_path: Path, kind: str
) -> None:
    ds, chunk, value = damaged(source, tmp_path / "ds", kind)
    before = scan_mcap(ds / REL).messages
    problems = verify_dataset(ds).problems
    assert len(problems) == 1, problems
    line = str(problems[0])
    assert line.startswith(f"{REL}: chunk at byte {chunk}: "), line
    assert EXPECT[kind] in line and str(value) in line, line
    report = repair_dataset(ds)
    assert not report.unfixed
    assert any(rel == REL and "rebuilt" in what for rel, what in report.actions)
    after = verify_dataset(ds)
    assert after.ok, after.problems
    assert scan_mcap(ds / REL).messages == before  # every message, in order, same bytes
    assert (ds / ".repair-backup" / "1" / REL).is_file()
    assert repair_dataset(ds).actions == []  # the rebuilt file is complete: nothing left to do


def test_a_clean_file_passes_and_each_damage_is_one_problem(source: Path, tmp_path: Path) -> None:
    clean = check_mcap((source / REL).read_bytes(), REL)
    assert clean.ok, clean.problems
    for kind in sorted(DAMAGE):
        path = tmp_path / f"{kind}.mcap"
        shutil.copy(source / REL, path)
        DAMAGE[kind](path)
        assert len(check_mcap(path.read_bytes(), path.name).problems) == 1, kind
