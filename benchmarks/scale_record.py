"""Parallel efficiency of `phri record`: ``--jobs 2`` vs ``--jobs 1``, and Ray vs processes.

Records ``--sessions`` (default 200) short `cup`/`none` sessions (``--duration`` s each,
default 3) three times into temporary folders, timing each whole `record_dataset` call:

* process executor, jobs = 1 (the baseline);
* process executor, jobs = ``--jobs`` (default 2): efficiency = t1 / (jobs · t_jobs);
* Ray executor (a local Ray with ``--jobs`` CPUs, start-up included), jobs = ``--jobs``:
  efficiency against the process executor at the same jobs = t_process / t_ray.

The three datasets are checked byte-identical. Target: process efficiency ≥ 0.8 on 2 cores.
Always exits 0. Run it on an otherwise idle machine: other load shows up as lost efficiency.

    python benchmarks/scale_record.py [--sessions 200] [--duration 3] [--jobs 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from phri_data.recorders.config import RecordConfig
from phri_data.recorders.record import record_dataset

TARGET_EFFICIENCY = 0.8


def _tree(root: Path) -> dict[str, bytes]:
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


def _timed(config: RecordConfig, out: Path, jobs: int, executor: str) -> float:
    start = time.perf_counter()
    record_dataset([config], out, jobs=jobs, executor=executor, name="scale")
    return time.perf_counter() - start


def run(sessions: int, duration: float, jobs: int) -> None:
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")
    config = RecordConfig(
        task="cup",
        learner="none",
        human="rational",
        sessions=sessions,
        seed=0,
        duration_s=duration,
    )
    with tempfile.TemporaryDirectory() as tmp:
        t1 = _timed(config, Path(tmp) / "p1" / "ds", 1, "process")
        tn = _timed(config, Path(tmp) / "pn" / "ds", jobs, "process")
        try:
            tray: float | None = _timed(config, Path(tmp) / "ray" / "ds", jobs, "ray")
        except Exception as err:  # Ray not installed or cannot start here
            print(f"ray executor skipped: {err}")
            tray = None
        same = _tree(Path(tmp) / "p1" / "ds") == _tree(Path(tmp) / "pn" / "ds")
        if tray is not None:
            same = same and _tree(Path(tmp) / "p1" / "ds") == _tree(Path(tmp) / "ray" / "ds")
    efficiency = t1 / (jobs * tn)
    print(f"{sessions} sessions x {duration:g} s (cup/none), cores: {os.cpu_count()}")
    print(f"process --jobs 1      {t1:7.1f} s   ({sessions / t1:5.1f} sessions/s)")
    print(f"process --jobs {jobs}      {tn:7.1f} s   ({sessions / tn:5.1f} sessions/s)")
    if tray is not None:
        print(f"ray --jobs {jobs}          {tray:7.1f} s   ({sessions / tray:5.1f} sessions/s)")
        print(f"ray vs process        {tn / tray:7.2f}   (same jobs; Ray start-up included)")
    print(f"outputs byte-identical: {same}")
    verdict = "PASS" if efficiency >= TARGET_EFFICIENCY and same else "FAIL"
    print(
        f"parallel efficiency --jobs {jobs} vs 1 = {efficiency:.2f}"
        f" (target >= {TARGET_EFFICIENCY}, outputs identical): {verdict}"
    )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=200)
    parser.add_argument("--duration", type=float, default=3.0)
    parser.add_argument("--jobs", type=int, default=2)
    a = parser.parse_args()
    run(a.sessions, a.duration, a.jobs)
