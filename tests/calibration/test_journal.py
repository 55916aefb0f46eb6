"""The calibration journal: durable lines, torn last line dropped, other specs refused."""

from __future__ import annotations

from pathlib import Path

import pytest

from phri_data.calibration.journal import Journal
from phri_data.errors import ConfigError

SPEC = {"format": "test", "seed": 0, "tasks": ["cup"]}


def test_entries_survive_a_reopen(tmp_path: Path) -> None:
    path = tmp_path / "journal.jsonl"
    j = Journal.open(path, SPEC)
    u = [0.1, 1 / 3, 0.7000000000000001]
    j.record(u, 2.5)
    j.record([0.2, 0.2, 0.2], 1.5)
    again = Journal.open(path, SPEC)
    assert again.lookup(u) == 2.5  # floats round-trip exactly
    assert again.best() == ((0.2, 0.2, 0.2), 1.5)
    assert again.lookup([0.1, 0.3333, 0.7]) is None


def test_a_torn_last_line_is_dropped(tmp_path: Path) -> None:
    path = tmp_path / "journal.jsonl"
    Journal.open(path, SPEC).record([0.5], 1.0)
    with path.open("ab") as f:
        f.write(b'{"u": [0.25], "lo')  # killed mid-write
    j = Journal.open(path, SPEC)
    assert j.entries == {(0.5,): 1.0}
    assert path.read_bytes().endswith(b"}\n")
    j.record([0.25], 3.0)
    assert Journal.open(path, SPEC).entries == {(0.5,): 1.0, (0.25,): 3.0}


def test_another_calibrations_journal_is_refused(tmp_path: Path) -> None:
    path = tmp_path / "journal.jsonl"
    Journal.open(path, SPEC).record([0.5], 1.0)
    with pytest.raises(ConfigError, match=r"differs in seed.*--overwrite"):
        Journal.open(path, {**SPEC, "seed": 1})
    fresh = Journal.open(path, {**SPEC, "seed": 1}, fresh=True)
    assert fresh.entries == {}


def test_a_damaged_journal_is_refused_with_its_line(tmp_path: Path) -> None:
    path = tmp_path / "journal.jsonl"
    Journal.open(path, SPEC)
    with path.open("ab") as f:
        f.write(b"not json\n")
    with pytest.raises(ConfigError, match="line 2 is not a journal entry"):
        Journal.open(path, SPEC)
    path.write_text("garbage\n")
    with pytest.raises(ConfigError, match="not a calibration journal"):
        Journal.open(path, SPEC)
