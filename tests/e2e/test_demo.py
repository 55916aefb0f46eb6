"""`phri demo` records the three study tasks x both learners and prints a summary."""

from __future__ import annotations

from pathlib import Path

import pytest
from helpers import run_cli

from phri_data.store.manifest import read_manifest


def test_demo_records_and_summarises(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = tmp_path / "demo"
    result = run_cli(capsys, "demo", "--out", str(out), "--sessions", "1", "--no-check", "--quiet")
    assert result.code == 0, result.err
    manifest = read_manifest(out / "dataset")
    tasks = {sid.split("-")[0] for sid in manifest.sessions}
    learners = {sid.split("-")[1] for sid in manifest.sessions}
    assert tasks == {"cup", "table", "laptop"} and learners == {"none", "map"}
    for task in ("cup", "table", "laptop"):
        assert any(line.split()[:2] == [task, "map"] for line in result.out.splitlines())
    assert f"wrote 6 sessions to {out / 'dataset'}" in result.out
    # re-running the demo replaces its own parts, and nothing else is ever deleted
    again = run_cli(capsys, "demo", "--out", str(out), "--sessions", "1", "--no-check", "--quiet")
    assert again.code == 0
    (out / "mine.txt").write_text("keep")
    refused = run_cli(capsys, "demo", "--out", str(out), "--no-check", "--quiet")
    assert refused.code == 2 and "not a phri demo folder" in refused.err
    assert (out / "mine.txt").read_text() == "keep"
