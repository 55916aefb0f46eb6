"""Independent readers of the study log files for the importer tests (numpy only, written from
the datasets README, not from the importer), and a helper to copy a few sessions to tmp."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import numpy as np

CORL_NAME = re.compile(r"^[a-z]+(\d)(\d)([AB])(\d+)\.csv$")
HRI_NAME = re.compile(r"^[a-z]+(\d+)(\d)([AB])(\d+)\.(csv|json)$")


def combinations(folder: Path, pattern: re.Pattern[str]) -> set[tuple[int, int, str, int]]:
    """Every participant × task × method × attempt named by a file in the kind folders."""
    found = set()
    for kind_dir in sorted(p for p in folder.iterdir() if p.is_dir()):
        for path in kind_dir.iterdir():
            m = pattern.match(path.name)
            assert m is not None, f"unexpected file name {path}"
            found.add((int(m.group(1)), int(m.group(2)), m.group(3), int(m.group(4))))
    return found


def row_major(path: Path, skip: int = 0) -> dict[str, np.ndarray]:
    """name -> values of a row-major CSV (``name,v1,v2,...`` per line) after `skip` lines."""
    out = {}
    for line in path.read_text().splitlines()[skip:]:
        name, *values = line.split(",")
        out[name] = np.array(values, dtype=np.float64)
    return out


def corl_force(folder: Path, stem: str) -> tuple[np.ndarray, np.ndarray]:
    rows = row_major(folder / "force" / f"force{stem}.csv")
    return rows["time"], np.stack([rows[f"tau_j{i}"] for i in range(1, 8)], axis=1)


def corl_tracked(folder: Path, stem: str) -> tuple[np.ndarray, np.ndarray]:
    rows = row_major(folder / "tracked" / f"tracked{stem}.csv", skip=1)
    return rows["time"], np.stack([rows[f"j{i}"] for i in range(1, 8)], axis=1)


def hri_force(folder: Path, stem: str, participant: int) -> tuple[np.ndarray, np.ndarray]:
    """Interaction samples as the study counted them: every other row for participants 0–7."""
    data = np.loadtxt(folder / "force" / f"force{stem}.csv", delimiter=",", ndmin=2)
    if participant <= 7:
        data = data[::2]
    return data[:, 0], data[:, 1:]


def hri_tracked(folder: Path, stem: str) -> tuple[np.ndarray, np.ndarray]:
    data = np.loadtxt(folder / "tracked" / f"tracked{stem}.csv", delimiter=",", ndmin=2)
    return data[:, 0], data[:, 1:]


def copy_sessions(src: Path, dst: Path, stems: list[str]) -> Path:
    """Copy the files of the sessions `stems` (e.g. "01B1") of a study folder to `dst`."""
    for kind_dir in sorted(p for p in src.iterdir() if p.is_dir()):
        (dst / kind_dir.name).mkdir(parents=True, exist_ok=True)
        for stem in stems:
            for path in kind_dir.glob(f"{kind_dir.name}{stem}.*"):
                shutil.copy2(path, dst / kind_dir.name / path.name)
    return dst
