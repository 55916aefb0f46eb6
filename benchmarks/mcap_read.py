"""Reading one session MCAP through each user of the record walker, in one process.

Records one 15 s `cup` session with the `map` learner, then times, interleaved and best of
``--repeats``, on the same file (page cache warm):

* `scan_mcap` of every topic (what `phri view` reads; its happy path is the fast loop);
* `scan_mcap` of the 1 kHz /joint_states only (the other messages are walked, not kept);
* `check_mcap` over an mmap of the file (what `phri dataset verify` asks of it);
* `recover_mcap` into a temporary file (what `phri dataset repair` runs on a damaged one);
* `decode_session` (what `repair` regenerates the tables from).

Printed: seconds per call and messages per second (the file's message count / time). Always
exits 0.

    python benchmarks/mcap_read.py [--repeats 5] [--duration 15]
"""

from __future__ import annotations

import argparse
import mmap
import os
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from phri_data.cli.main import main
from phri_data.store.mcapfile.check import check_mcap
from phri_data.store.mcapfile.decode import decode_session
from phri_data.store.mcapfile.recovery import recover_mcap
from phri_data.store.mcapfile.scan import scan_mcap


def _checked(path: Path) -> None:
    with path.open("rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as buf:
        check = check_mcap(buf, path.name)
        assert check.ok, check.problems


def run(repeats: int, duration: float) -> None:
    os.environ["RERUN_ANALYTICS"] = "0"
    with tempfile.TemporaryDirectory() as tmp:
        ds = Path(tmp) / "ds"
        args = ["record", "--task", "cup", "--learner", "map", "--sessions", "1"]
        main([*args, "--duration", str(duration), "--seed", "0", "--out", str(ds), "--quiet"])
        mcap = next((ds / "sessions").glob("*.mcap"))
        out = Path(tmp) / "recovered.mcap"
        n = scan_mcap(mcap).message_count()
        cases: dict[str, Callable[[], object]] = {
            "scan_mcap (all topics)": lambda: scan_mcap(mcap),
            "scan_mcap (/joint_states)": lambda: scan_mcap(mcap, ["/joint_states"]),
            "check_mcap": lambda: _checked(mcap),
            "recover_mcap": lambda: recover_mcap(mcap, out),
            "decode_session": lambda: decode_session(mcap),
        }
        best = dict.fromkeys(cases, float("inf"))
        for fn in cases.values():  # warm-up: imports, page cache
            fn()
        for _ in range(repeats):
            for name, fn in cases.items():
                start = time.perf_counter()
                fn()
                best[name] = min(best[name], time.perf_counter() - start)
        print(f"{mcap.name}: {mcap.stat().st_size / 1e6:.1f} MB, {n} messages")
        for name, t in best.items():
            print(f"  {name:28s} {t * 1e3:8.1f} ms  {n / t / 1e6:6.2f} M messages/s")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--duration", type=float, default=15.0)
    ns = parser.parse_args()
    run(ns.repeats, ns.duration)
