"""Helpers for end-to-end tests: run the CLI in-process or as the console script."""

from __future__ import annotations

import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

from phri_data.cli.main import main


@dataclass
class CliResult:
    code: int
    out: str
    err: str


def run_cli(capsys: object, *args: str) -> CliResult:
    """Run `phri ARGS` in-process, capturing stdout/stderr with pytest's capsys."""
    code = main(list(args))
    captured = capsys.readouterr()  # type: ignore[attr-defined]
    return CliResult(code, captured.out, captured.err)


def run_script(*args: str, timeout: float = 600) -> subprocess.CompletedProcess[str]:
    """Run `python -m phri_data.cli.main ARGS` as a separate process."""
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    return subprocess.run(
        [sys.executable, "-m", "phri_data.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        check=False,
    )


def rerun_cli(*args: str | Path, timeout: float = 300) -> subprocess.CompletedProcess[str]:
    """Run the `rerun` CLI shipped with rerun-sdk."""
    exe = Path(sys.executable).with_name("rerun")
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    return subprocess.run(
        [str(exe), *map(str, args)],
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
        check=False,
    )


def tree_bytes(root: Path) -> dict[str, bytes]:
    """Every file under root, relative POSIX path -> content."""
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def rrd_columns(rrd: Path) -> set[tuple[str, str]]:
    """(entity path, "Archetype:component") pairs of an .rrd, from `rerun rrd print`."""
    result = rerun_cli("rrd", "print", rrd)
    if result.returncode != 0:
        raise AssertionError(result.stderr)
    pairs = set()
    for line in result.stdout.splitlines():
        if not line.startswith("Chunk(") or " - data columns: [" not in line:
            continue
        head, cols = line.rsplit(" - data columns: [", 1)
        entity = head.rsplit(" - ", 1)[1]
        for col in cols.rstrip("]").split():
            pairs.add((entity, col))
    return pairs


def rrd_rows(rrd: Path) -> dict[tuple[str, str], int]:
    """Rows per (entity path, "Archetype:component") of an .rrd, from `rerun rrd print`."""
    result = rerun_cli("rrd", "print", rrd)
    if result.returncode != 0:
        raise AssertionError(result.stderr)
    rows: dict[tuple[str, str], int] = {}
    for line in result.stdout.splitlines():
        if not line.startswith("Chunk(") or " - data columns: [" not in line:
            continue
        head, cols = line.rsplit(" - data columns: [", 1)
        entity = head.rsplit(" - ", 1)[1]
        count = int(head.split(" with ", 1)[1].split(" rows", 1)[0])
        for col in cols.rstrip("]").split():
            rows[(entity, col)] = rows.get((entity, col), 0) + count
    return rows
