"""Ray across nodes: efficiency of `--executor ray` on 2 nodes against 1 (record, evaluate).

Starts a 1-node Ray cluster (`ray start --head --num-cpus 1`) on this machine and, through
RAY_ADDRESS, records ``--sessions`` (default 100) `cup`/`none` sessions of ``--duration`` s
(default 10: a study session is 15 s; a few-second session measures mostly Ray's per-task
and start-up cost), then evaluates that dataset in closed loop with learner `none` (every session
re-simulated); stops it; then the same record, and the evaluation of the same dataset, on a
2-node cluster (that head plus `ray start --address HEAD --num-cpus 1`). Each time is the
whole `record_dataset` / `evaluate` call (joining the cluster, the workers' start-up and
imports, writing the outputs), not the cluster's start. Efficiency = t1 / (2 · t2): 1.0 is a
perfect 2× speed-up. The record's caller commits sessions (tables and manifest rewritten)
while the workers run, sharing 2 cores with the two workers. Outputs are checked
byte-identical between the clusters. Target >= 0.7 for both. The nodes are
`phri_data.ray_nodes.LocalRayCluster`'s: only their own processes are stopped, even on
failure (never `ray stop`, which would stop every Ray on the machine). Always exits 0; run it
on an otherwise idle machine.

    python benchmarks/ray_nodes.py [--sessions 100] [--duration 10]
"""

from __future__ import annotations

import os

# One BLAS thread, as under the `phri` CLI (set before numpy loads; an explicit setting wins).
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")
os.environ["RAY_AUTH_MODE"] = "disabled"  # throwaway clusters of this machine's own
os.environ.pop("RAY_ADDRESS", None)

import argparse  # noqa: E402
import shutil  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from collections.abc import Iterator  # noqa: E402
from contextlib import contextmanager  # noqa: E402
from pathlib import Path  # noqa: E402

from phri_data.evaluators.evaluate import evaluate  # noqa: E402
from phri_data.ray_nodes import LocalRayCluster  # noqa: E402
from phri_data.recorders.config import RecordConfig  # noqa: E402
from phri_data.recorders.record import record_dataset  # noqa: E402

TARGET_EFFICIENCY = 0.7


def _tree(root: Path) -> dict[str, bytes]:
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


@contextmanager
def cluster(nodes: int) -> Iterator[str]:
    """`nodes` Ray nodes of 1 CPU each on this machine; yields the head's address."""
    local = LocalRayCluster(dict(os.environ))
    try:
        for _ in range(nodes):
            local.add_node(cpus=1)
        yield local.address
    finally:
        local.stop()
        for temp in local.temps:
            shutil.rmtree(temp, ignore_errors=True)


def _timed_runs(
    config: RecordConfig, root: Path, address: str, evaluated: Path
) -> tuple[float, float]:
    """Seconds of the record into ``root/ds`` and of the closed-loop evaluation of the dataset
    `evaluated` into ``root/ev``, on the cluster at `address`."""
    os.environ["RAY_ADDRESS"] = address
    try:
        start = time.perf_counter()
        record_dataset([config], root / "ds", jobs=2, executor="ray", name="ray-nodes")
        recorded = time.perf_counter()
        evaluate(evaluated, ["none"], "closed-loop", root / "ev", jobs=2, executor="ray")
        return recorded - start, time.perf_counter() - recorded
    finally:
        os.environ.pop("RAY_ADDRESS", None)


def run(sessions: int, duration: float) -> None:
    config = RecordConfig(
        task="cup", learner="none", human="rational", sessions=sessions, seed=0, duration_s=duration
    )
    with tempfile.TemporaryDirectory() as tmp:
        one, two = Path(tmp) / "n1", Path(tmp) / "n2"
        with cluster(1) as address:
            rec1, ev1 = _timed_runs(config, one, address, one / "ds")
        with cluster(2) as address:
            rec2, ev2 = _timed_runs(config, two, address, one / "ds")
        same = _tree(one / "ds") == _tree(two / "ds")
        ev_one, ev_two = _tree(one / "ev"), _tree(two / "ev")
        same = same and ev_one.keys() == ev_two.keys()
        for rel, data in ev_one.items():  # of the same dataset; they may name their folder
            same = same and data.replace(b"/n1/ev", b"/n2/ev") == ev_two[rel]
    eff_rec, eff_ev = rec1 / (2 * rec2), ev1 / (2 * ev2)
    print(f"{sessions} sessions x {duration:g} s (cup/none), cores: {os.cpu_count()}")
    print(f"record    1 node  x 1 CPU   {rec1:7.1f} s   ({sessions / rec1:5.1f} sessions/s)")
    print(f"record    2 nodes x 1 CPU   {rec2:7.1f} s   ({sessions / rec2:5.1f} sessions/s)")
    print(f"evaluate  1 node  x 1 CPU   {ev1:7.1f} s   ({sessions / ev1:5.1f} sessions/s)")
    print(f"evaluate  2 nodes x 1 CPU   {ev2:7.1f} s   ({sessions / ev2:5.1f} sessions/s)")
    print(f"outputs byte-identical: {same}")
    ok = min(eff_rec, eff_ev) >= TARGET_EFFICIENCY and same
    print(
        f"efficiency 2 nodes vs 1 = t1 / (2 t2): record {eff_rec:.2f}, closed-loop evaluate "
        f"{eff_ev:.2f} (target >= {TARGET_EFFICIENCY} each: {'PASS' if ok else 'FAIL'})"
    )


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sessions", type=int, default=100)
    parser.add_argument("--duration", type=float, default=10.0)
    a = parser.parse_args()
    run(a.sessions, a.duration)
