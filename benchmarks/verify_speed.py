"""`phri dataset verify` throughput against `sha256sum` over the same files, in the same run.

Records ``--sessions`` 15 s sessions (cup, map; ``--jobs`` processes) into a temporary dataset,
reads every file once so both sides start from the page cache, then times, best of
``--repeats``:

* `phri_data.datasets.verify.verify_dataset` in this process: every sha256, every MCAP chunk
  decompressed and CRC-checked, the message indexes, the Parquet tables decoded and checked,
  the cross-table checks (its thread pool over files, as the CLI runs it);
* one ``sha256sum`` process over the same files (checksums only).

Prints both throughputs in MB/s (dataset bytes / wall time) and their ratio (target >= 0.5;
PASS/FAIL, exit status 0 either way).

    python benchmarks/verify_speed.py [--sessions 4] [--jobs 2] [--repeats 3]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import shutil  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from phri_data.datasets.integrity.verify import verify_dataset  # noqa: E402
from phri_data.recorders.config import RecordConfig  # noqa: E402
from phri_data.recorders.record import record_dataset  # noqa: E402

TARGET_RATIO = 0.5


def best_time(fn: object, repeats: int) -> float:
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()  # type: ignore[operator]
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=4)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    sha256sum = shutil.which("sha256sum")
    if sha256sum is None:
        raise SystemExit("sha256sum not found")
    with tempfile.TemporaryDirectory(prefix="phri-verify-") as tmp:
        root = Path(tmp) / "ds"
        config = RecordConfig(task="cup", learner="map", human="rational", sessions=args.sessions)
        t0 = time.perf_counter()
        record_dataset([config], root, jobs=args.jobs)
        files = sorted(str(p) for p in root.rglob("*") if p.is_file())
        size = sum(os.path.getsize(f) for f in files)
        print(
            f"recorded {args.sessions} sessions ({len(files)} files, {size / 1e6:.1f} MB) "
            f"in {time.perf_counter() - t0:.1f} s"
        )
        for f in files:  # warm the page cache for both sides
            Path(f).read_bytes()
        report = verify_dataset(root)
        assert report.ok, report.problems
        verify_s = best_time(lambda: verify_dataset(root), args.repeats)
        sha_s = best_time(
            lambda: subprocess.run([sha256sum, *files], check=True, capture_output=True),
            args.repeats,
        )
    verify_mb_s, sha_mb_s = size / 1e6 / verify_s, size / 1e6 / sha_s
    ratio = verify_mb_s / sha_mb_s
    print(f"phri dataset verify: {verify_mb_s:7.1f} MB/s ({verify_s * 1e3:.0f} ms)")
    print(f"sha256sum:           {sha_mb_s:7.1f} MB/s ({sha_s * 1e3:.0f} ms)")
    verdict = "PASS" if ratio >= TARGET_RATIO else "FAIL"
    print(f"ratio {ratio:.2f} (target >= {TARGET_RATIO}) {verdict}")


if __name__ == "__main__":
    main()
