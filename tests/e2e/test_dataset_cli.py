"""`phri dataset info|verify|repair|sql|merge|split` end to end through the console entry point."""

from __future__ import annotations

import csv
import io
import json
import platform
import shutil
from pathlib import Path

import pyarrow.parquet as pq
import pytest
from helpers import run_cli, tree_bytes

from phri_data.cli.main import main
from phri_data.schema.records import FORMAT_VERSION
from phri_data.store.manifest import read_manifest

SESSIONS = ["cup-none-rational-s0-0000", "cup-none-rational-s0-0001"]
COMMANDS = ("info", "verify", "repair", "sql", "merge", "split")


@pytest.fixture(scope="module")
def dataset(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dscli") / "ds"
    args = ["record", "--task", "cup", "--learner", "none", "--sessions", "2", "--seed", "0"]
    assert main([*args, "--duration", "3", "--quiet", "--out", str(out)]) == 0
    return out


@pytest.fixture
def copy(dataset: Path, tmp_path: Path) -> Path:
    target = tmp_path / "copy"
    shutil.copytree(dataset, target)
    return target


def test_every_command_has_help_with_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    for command in COMMANDS:
        result = run_cli(capsys, "dataset", command, "--help")
        assert (
            result.code == 0 and "Example" in result.out and f"phri dataset {command}" in result.out
        )


def test_info_prints_the_summary_table(capsys: pytest.CaptureFixture[str], dataset: Path) -> None:
    result = run_cli(capsys, "dataset", "info", str(dataset))
    assert result.code == 0, result.err
    lines = result.out.splitlines()
    assert lines[1].startswith(f"format version  {FORMAT_VERSION}")
    assert lines[2].startswith(f"versions        python {platform.python_version()}, filterpy ")
    assert "sessions        2" in lines and "tasks           cup (2)" in lines
    assert any(line.startswith("duration        6.0 s") for line in lines)
    assert lines[-1].split() == ["cup", "none", "rational", "2", "6.0"]


def test_verify_exit_status_and_repair(capsys: pytest.CaptureFixture[str], copy: Path) -> None:
    assert (
        run_cli(capsys, "dataset", "verify", str(copy), "--quiet").out.strip().endswith("checked)")
    )
    steps = copy / "tables" / "steps" / f"{SESSIONS[1]}.parquet"
    original = steps.read_bytes()
    steps.write_bytes(original[: len(original) // 3])
    result = run_cli(capsys, "dataset", "verify", str(copy), "--quiet")
    assert result.code == 1
    problems = [line for line in result.out.splitlines() if line.startswith("tables/steps/")]
    assert problems and all(SESSIONS[1] in line for line in problems)
    assert result.out.splitlines()[-1].startswith(f"{copy}: 2 problems")
    result = run_cli(capsys, "dataset", "repair", str(copy), "--quiet")
    assert result.code == 0, result.out
    assert f"replaced files are kept in {copy / '.repair-backup' / '1'}" in result.out
    assert result.out.splitlines()[-1].startswith(f"{copy}: ok")
    assert steps.read_bytes() == original
    assert (copy / ".repair-backup" / "1" / steps.relative_to(copy)).stat().st_size > 0


def test_sql_prints_writes_csv_and_parquet(
    capsys: pytest.CaptureFixture[str], dataset: Path, tmp_path: Path
) -> None:
    before = tree_bytes(dataset)
    query = "SELECT session_id, n_steps, theta_star FROM sessions ORDER BY session_id"
    table = run_cli(capsys, "dataset", "sql", str(dataset), query)
    assert table.code == 0 and table.out.splitlines()[0].split() == [
        "session_id",
        "n_steps",
        "theta_star",
    ]
    assert f"{SESSIONS[0]}  3000     [1, 1]" in table.out and "(2 rows)" in table.out
    rows = list(
        csv.reader(io.StringIO(run_cli(capsys, "dataset", "sql", str(dataset), query, "--csv").out))
    )
    assert rows == [
        ["session_id", "n_steps", "theta_star"],
        [SESSIONS[0], "3000", "[1.0, 1.0]"],
        [SESSIONS[1], "3000", "[1.0, 1.0]"],
    ]
    out = tmp_path / "result.parquet"
    written = run_cli(capsys, "dataset", "sql", str(dataset), query, "--parquet", str(out))
    assert written.out.strip() == f"wrote 2 rows to {out}"
    assert pq.read_table(out).column("session_id").to_pylist() == SESSIONS
    for bad in (
        ["--parquet", str(dataset / "tables" / "x.parquet")],
        ["--parquet", str(out)],
        ["--csv", "--parquet", str(tmp_path / "y.parquet")],
    ):
        failed = run_cli(capsys, "dataset", "sql", str(dataset), query, *bad)
        assert failed.code == 2 and failed.err.count("\n") == 1
    denied = run_cli(capsys, "dataset", "sql", str(dataset), "DELETE FROM sessions")
    assert denied.code == 2 and "only SELECT" in denied.err
    assert tree_bytes(dataset) == before


def test_merge_and_split(
    capsys: pytest.CaptureFixture[str], dataset: Path, copy: Path, tmp_path: Path
) -> None:
    before = tree_bytes(dataset)
    merged = tmp_path / "merged"
    result = run_cli(
        capsys, "dataset", "merge", str(dataset), str(copy), "--out", str(merged), "--quiet"
    )
    assert result.code == 0, result.err
    assert result.out.count("(kept once)") == 2 and f"wrote 2 sessions to {merged}" in result.out
    assert list(read_manifest(merged).sessions) == SESSIONS
    parts = tmp_path / "parts"
    result = run_cli(
        capsys,
        "dataset",
        "split",
        str(merged),
        "--by",
        "participant",
        "--out",
        str(parts),
        "--quiet",
    )
    assert result.code == 0 and result.out.count("wrote 1 sessions to") == 2
    for part in sorted(parts.iterdir()):
        assert run_cli(capsys, "dataset", "verify", str(part), "--quiet").code == 0
    bad = run_cli(
        capsys, "dataset", "split", str(merged), "--by", "colour", "--out", str(tmp_path / "c")
    )
    assert bad.code == 2 and "task, learner, participant" in bad.err
    assert tree_bytes(dataset) == before


def test_a_damaged_file_table_is_one_line_exit_2_and_repair_fixes_it(
    capsys: pytest.CaptureFixture[str], copy: Path
) -> None:
    table = copy / "tables" / "files.parquet"
    data = bytearray(table.read_bytes())
    data[len(data) // 2] ^= 0x01  # same size, other content
    table.write_bytes(bytes(data))
    before = tree_bytes(copy)
    for args in (
        ("info", str(copy)),
        ("sql", str(copy), "SELECT count(*) FROM sessions"),
        ("split", str(copy), "--by", "task", "--out", str(copy.parent / "parts"), "--quiet"),
    ):
        result = run_cli(capsys, "dataset", *args)
        lines = [line for line in result.err.splitlines() if line.strip()]
        assert result.code == 2 and len(lines) == 1, (args, result.err)
        assert "files.parquet: sha256 differs from dataset.json" in lines[0], lines[0]
        assert "repair" in lines[0] and "Traceback" not in result.err
    assert run_cli(capsys, "dataset", "verify", str(copy), "--quiet").code == 1
    assert tree_bytes(copy) == before and not (copy.parent / "parts").exists()
    assert run_cli(capsys, "dataset", "repair", str(copy), "--quiet").code == 0
    assert run_cli(capsys, "dataset", "verify", str(copy), "--quiet").code == 0
    assert list(read_manifest(copy).sessions) == SESSIONS


def test_a_legacy_dataset_is_read_and_migrated_by_repair(
    capsys: pytest.CaptureFixture[str], dataset: Path, copy: Path
) -> None:
    manifest = read_manifest(copy)
    head = {
        "format_version": "1.5.0",
        "name": manifest.name,
        "created_by": manifest.created_by,
        "generator": dict(manifest.generator),
        "provenance": manifest.provenance,
        "sessions": list(manifest.sessions),
        "files": {p: {"sha256": e.sha256, "bytes": e.bytes} for p, e in manifest.files.items()},
    }
    (copy / "dataset.json").write_text(json.dumps(head, sort_keys=True, indent=2) + "\n")
    (copy / "tables" / "files.parquet").unlink()
    info = run_cli(capsys, "dataset", "info", str(copy))
    assert info.code == 0 and "format version  1.5.0" in info.out, info.err
    assert run_cli(capsys, "dataset", "repair", str(copy), "--quiet").code == 0
    for rel in ("dataset.json", "tables/files.parquet"):
        assert (copy / rel).read_bytes() == (dataset / rel).read_bytes(), rel
    assert run_cli(capsys, "dataset", "verify", str(copy), "--quiet").code == 0
