"""`phri view --save` on a 15 s session vs. a plain `rerun mcap convert` of the same file.

Records one 15 s `cup` session with the `map` learner (corrections, replans, hand prediction:
every layer is drawn), then times, interleaved and best of ``--repeats``:

* baseline: ``rerun mcap convert SESSION.mcap -o base.rrd`` (Rust, a separate process);
* ``phri view SESSION.mcap --save out.rrd`` as the console command (a fresh Python process,
  so it includes starting Python and importing what the command uses: typer with pydantic,
  rerun-sdk with numpy and pyarrow, mcap; pandas, which pyarrow would import to ask whether
  an array is a pandas object, is kept out; the task scene (pinocchio) and the scan and decoding
  of the streams run in a helper process on the other core, `phri_data.viz.helper`);
* the same work in a warm process (`phri_data.viz.view.view`, what the command runs after its
  imports);
* for reference, ``python -c "import rerun"`` alone: the floor of any command that builds a
  recording with rerun-sdk.

Printed: all times and the ratios to the baseline; the target (≤ 3) is judged on the
command. Always exits 0.

    python benchmarks/view_convert.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from phri_data.cli.main import main
from phri_data.viz.view import rerun_cli, view

TARGET_RATIO = 3.0


def _timed(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, check=True, capture_output=True)
    return time.perf_counter() - start


def run(repeats: int) -> None:
    env_note = "RERUN_ANALYTICS=0"
    os.environ["RERUN_ANALYTICS"] = "0"
    with tempfile.TemporaryDirectory() as tmp:
        ds = Path(tmp) / "ds"
        args = ["record", "--task", "cup", "--learner", "map", "--sessions", "1"]
        main([*args, "--duration", "15", "--seed", "0", "--out", str(ds), "--quiet"])
        mcap = next((ds / "sessions").glob("*.mcap"))
        convert = [rerun_cli(), "mcap", "convert", str(mcap), "-o", f"{tmp}/base.rrd"]
        command = [sys.executable, "-m", "phri_data.cli.main", "view", str(mcap)]
        command += ["--save", f"{tmp}/cli.rrd"]
        import_rerun = [sys.executable, "-c", "import rerun"]
        view(mcap, None, None, Path(tmp) / "warm.rrd")  # warm-up: imports, caches
        base, cli, warm, sdk = [], [], [], []
        for _ in range(repeats):
            base.append(_timed(convert))
            cli.append(_timed(command))
            start = time.perf_counter()
            view(mcap, None, None, Path(tmp) / "warm.rrd")
            warm.append(time.perf_counter() - start)
            sdk.append(_timed(import_rerun))
        b, c, w, r = min(base), min(cli), min(warm), min(sdk)
        size_mb = mcap.stat().st_size / 1e6
    print(f"session: 15 s cup/map, MCAP {size_mb:.1f} MB ({env_note}), best of {repeats}")
    print(f"rerun mcap convert            {b:6.3f} s")
    print(f"phri view --save (command)    {c:6.3f} s   ratio {c / b:5.2f}")
    print(f"phri view --save (warm)       {w:6.3f} s   ratio {w / b:5.2f}")
    print(f"python -c 'import rerun'      {r:6.3f} s   ratio {r / b:5.2f}")
    verdict = "PASS" if c / b <= TARGET_RATIO else "FAIL"
    print(f"target: command ratio <= {TARGET_RATIO:.0f}: {verdict} ({c / b:.2f})")


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    run(parser.parse_args().repeats)
