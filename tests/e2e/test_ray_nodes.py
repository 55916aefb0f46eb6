"""`--executor ray` across two Ray nodes: a head (`ray start --head`) and a second node that
joins it (`ray start --address HEAD`), one CPU each, both on this machine. A 200-session
`phri record` and a closed-loop `phri evaluate` run on that cluster (RAY_ADDRESS) give the
same bytes as the process executor (run meanwhile, on a background thread: starting the
nodes is mostly waiting), and the record's tasks ran on both nodes.

The nodes are `phri_data.ray_nodes.LocalRayCluster`'s: each has its own private temp dir, so
its worker logs tell which tasks it ran. Teardown stops exactly the processes that name those
folders and their children (never `ray stop`), then checks that none survives."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NoReturn

import pytest
from helpers import tree_bytes

from phri_data.ray_nodes import LocalRayCluster, processes_naming

pytestmark = pytest.mark.slow

SESSIONS = 200
RECORD = ["record", "--task", "cup", "--learner", "none", "--sessions", str(SESSIONS)]
RECORD += ["--seed", "7", "--duration", "0.5", "--quiet"]
SMALL = ["record", "--task", "cup", "--learner", "none", "--sessions", "3", "--seed", "3"]
SMALL += ["--duration", "1", "--arm", "impedance", "--quiet"]
EVALUATE = ["--learners", "map,none", "--mode", "closed-loop", "--quiet"]
MIN_SHARE = 0.2
"""Each node must run at least this share of the record's tasks (an even split is 0.5)."""


@pytest.fixture
def cluster(missing_tool: Callable[[str], NoReturn]) -> Iterator[LocalRayCluster]:
    try:
        import ray  # noqa: F401
    except ImportError:
        missing_tool('the ray extra is not installed (pip install -e ".[ray]")')
    if not Path("/proc/self/cmdline").exists():
        pytest.skip("needs Linux /proc to find the cluster's processes")
    env = {**os.environ, "RAY_AUTH_MODE": "disabled", "RERUN_ANALYTICS": "0"}
    env.pop("RAY_ADDRESS", None)
    local = LocalRayCluster(env)
    try:
        yield local
    finally:
        local.stop()
        survivors = processes_naming(local.temps)
        for temp in local.temps:
            shutil.rmtree(temp, ignore_errors=True)
        assert not survivors, f"Ray processes of this test survived: {sorted(survivors)}"
        assert not any(t.exists() for t in local.temps)


def _phri(args: list[str], env: dict[str, str]) -> None:
    done = subprocess.run(
        [sys.executable, "-m", "phri_data.cli.main", *args],
        env=env,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert done.returncode == 0, done.stderr


def _nodes(address: str, env: dict[str, str]) -> list[dict[str, object]]:
    """The cluster's nodes (`ray.nodes()`), seen by a fresh driver."""
    probe = (
        f"import json, ray; ray.init(address={address!r}, log_to_driver=False); "
        "print(json.dumps([{'alive': n['Alive'], 'cpus': n['Resources'].get('CPU', 0)} "
        "for n in ray.nodes()]))"
    )
    done = subprocess.run(
        [sys.executable, "-c", probe], env=env, capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    nodes: list[dict[str, object]] = json.loads(done.stdout.strip().splitlines()[-1])
    return nodes


def test_record_and_closed_loop_evaluate_on_two_nodes_equal_process_bytes(
    cluster: LocalRayCluster, tmp_path: Path
) -> None:
    env = cluster.env
    ray_ds, proc_ds = tmp_path / "ray" / "ds", tmp_path / "proc" / "ds"  # dataset name "ds"
    small, ray_ev, proc_ev = tmp_path / "small", tmp_path / "ev-ray", tmp_path / "ev-proc"
    with ThreadPoolExecutor(1) as background:  # the process-executor baselines, meanwhile
        small_done = background.submit(_phri, [*SMALL, "--out", str(small)], env)
        baselines = [
            background.submit(_phri, [*RECORD, "--out", str(proc_ds)], env),
            background.submit(
                _phri, ["evaluate", str(small), *EVALUATE, "--out", str(proc_ev)], env
            ),
        ]
        head = cluster.add_node(cpus=1)
        second = cluster.add_node(cpus=1)
        nodes = _nodes(cluster.address, env)  # (a retried start leaves a dead node listed)
        assert [n["cpus"] for n in nodes if n["alive"]] == [1.0, 1.0], nodes

        on_ray = {**env, "RAY_ADDRESS": cluster.address}
        _phri([*RECORD, "--executor", "ray", "--jobs", "2", "--out", str(ray_ds)], on_ray)
        counts = [cluster.tasks_run(t, "record_campaign_task") for t in (head, second)]
        assert sum(counts) == SESSIONS, counts  # one task per session, each run once
        assert min(counts) >= MIN_SHARE * SESSIONS, f"tasks per node {counts}"

        small_done.result()
        evaluate = ["evaluate", str(small), *EVALUATE, "--executor", "ray", "--out", str(ray_ev)]
        _phri(evaluate, on_ray)
        assert sum(cluster.tasks_run(t, "run_campaign") for t in (head, second)) == 6
        cluster.stop()
        for done in baselines:
            done.result()
    got, want = tree_bytes(ray_ds), tree_bytes(proc_ds)
    assert len([r for r in want if r.endswith(".mcap")]) == SESSIONS
    # dataset.json too: name (the folder's), config, file hashes, provenance
    assert {"dataset.json", "tables/sessions.parquet"} <= want.keys()
    assert got.keys() == want.keys()
    assert [r for r in want if got[r] != want[r]] == []
    got, want = tree_bytes(ray_ev), tree_bytes(proc_ev)
    assert "metrics.parquet" in want and got.keys() == want.keys()
    for rel in want:  # report.md and evaluation.json may name the output folder
        assert got[rel] == want[rel].replace(b"ev-proc", b"ev-ray"), rel
