"""Start-up time of `phri --help` and `phri list` against the interpreter's own start.

Times, interleaved and best of ``--repeats``, each command as a fresh process (what a user
waits for at the shell):

* baseline: ``python -c pass`` (the interpreter and site start-up alone);
* ``phri --help``, ``phri list learners``, ``phri list tasks``, ``phri list humans``,
  ``phri list profiles``, each as ``python -m phri_data.cli.main ...`` (the ``phri`` console
  script runs the same).

Printed: each time and its ratio to the baseline; the last line the slowest command's ratio,
judged PASS/FAIL on the issue's target (every command within 0.3 s). Always exits 0.

    python benchmarks/cli_startup.py [--repeats 7]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

TARGET_S = 0.3
COMMANDS = (
    ("--help",),
    ("list", "learners"),
    ("list", "tasks"),
    ("list", "humans"),
    ("list", "profiles"),
)


def _wall_s(command: list[str], env: dict[str, str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True, env=env)
    return time.perf_counter() - start


def run(repeats: int) -> None:
    env = {**os.environ, "RERUN_ANALYTICS": "0"}
    base_cmd = [sys.executable, "-c", "pass"]
    commands = {
        "phri " + " ".join(args): [sys.executable, "-m", "phri_data.cli.main", *args]
        for args in COMMANDS
    }
    for command in (base_cmd, *commands.values()):  # warm-up: page cache, .pyc files
        _wall_s(command, env)
    base: list[float] = []
    times: dict[str, list[float]] = {name: [] for name in commands}
    for _ in range(repeats):
        base.append(_wall_s(base_cmd, env))
        for name, command in commands.items():
            times[name].append(_wall_s(command, env))
    b = min(base)
    print(f"best of {repeats}, each a fresh process")
    print(f"python -c pass (baseline)     {b:6.3f} s")
    for name, values in times.items():
        print(f"{name:29s} {min(values):6.3f} s   ratio {min(values) / b:5.2f}")
    slowest = max(times, key=lambda name: min(times[name]))
    worst = min(times[slowest])
    verdict = "PASS" if worst <= TARGET_S else "FAIL"
    print(
        f"target: every command <= {TARGET_S} s: {verdict} (slowest {slowest} {worst:.3f} s, "
        f"ratio to the interpreter's start {worst / b:.2f})"
    )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    run(parser.parse_args().repeats)
