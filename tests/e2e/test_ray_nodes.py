"""`--executor ray` across two Ray nodes: a head (`ray start --head`) and a second node that
joins it (`ray start --address HEAD`), one CPU each, both on this machine. A 200-session
`phri record` and a closed-loop `phri evaluate` run on that cluster (RAY_ADDRESS) give the
same bytes as the process executor (run meanwhile, on a background thread: starting the
nodes is mostly waiting), and the record's tasks ran on both nodes.

Each node has its own short private ``--temp-dir`` (Ray's socket paths are limited to ~107
characters), so a node's worker logs tell which tasks it ran (Ray marks each task in its
worker's stdout with ``:task_name:NAME``). Teardown stops exactly the processes that name
those folders (never `ray stop`, which would stop every Ray on the machine) and their
children, then checks that none survives."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import NoReturn

import pytest
from helpers import tree_bytes

pytestmark = pytest.mark.slow

SESSIONS = 200
RECORD = ["record", "--task", "cup", "--learner", "none", "--sessions", str(SESSIONS)]
RECORD += ["--seed", "7", "--duration", "0.5", "--quiet"]
SMALL = ["record", "--task", "cup", "--learner", "none", "--sessions", "3", "--seed", "3"]
SMALL += ["--duration", "1", "--arm", "impedance", "--quiet"]
EVALUATE = ["--learners", "map,none", "--mode", "closed-loop", "--quiet"]
MIN_SHARE = 0.2
"""Each node must run at least this share of the record's tasks (an even split is 0.5)."""


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("", 0))
        return int(s.getsockname()[1])


def _processes_naming(folders: list[Path]) -> set[int]:
    """Pids whose command line names one of `folders`, with all their descendants (Ray's
    agents and workers rename themselves ``ray::...``), from /proc."""
    needles = [str(f).encode() for f in folders]
    children: dict[int, list[int]] = {}
    named: set[int] = set()
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes()
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
        except (OSError, ValueError, IndexError):
            continue  # exited meanwhile
        children.setdefault(ppid, []).append(int(entry.name))
        if any(n in cmdline for n in needles):
            named.add(int(entry.name))
    out, todo = set(), list(named)
    while todo:
        pid = todo.pop()
        if pid not in out:
            out.add(pid)
            todo.extend(children.get(pid, []))
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def _stop(pids: set[int], grace_s: float = 5.0) -> None:
    """SIGTERM `pids`, then SIGKILL whatever is still alive after `grace_s` s."""
    for sig in (signal.SIGTERM, signal.SIGKILL):
        for pid in pids:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, sig)
        deadline = time.monotonic() + grace_s
        while any(_alive(p) for p in pids) and time.monotonic() < deadline:
            time.sleep(0.1)
        pids = {p for p in pids if _alive(p)}
        if not pids:
            return


class LocalCluster:
    """Ray nodes on this machine started with the `ray` CLI, one private temp dir each."""

    def __init__(self, env: dict[str, str]) -> None:
        self.env = env
        self.ray = str(Path(sys.executable).with_name("ray"))
        self.temps: list[Path] = []
        self.address = ""

    def add_node(self, cpus: int) -> Path:
        """Start the head (first call) or a node joining it, with `cpus` CPUs; its temp dir."""
        temp = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))  # short: socket path limit
        self.temps.append(temp)
        cmd = [self.ray, "start", "--num-cpus", str(cpus), "--temp-dir", str(temp)]
        cmd += ["--object-store-memory", str(100 * 2**20), "--disable-usage-stats"]
        if self.address:
            cmd += ["--address", self.address]
        else:
            cmd += ["--head", "--port", "0", "--include-dashboard", "false"]
            cmd += ["--dashboard-port", str(_free_port())]
        for _attempt in range(2):  # Ray gives a node 30 s to register: one retry under load
            done = subprocess.run(cmd, env=self.env, capture_output=True, text=True, timeout=120)
            if done.returncode == 0:
                break
            _stop(_processes_naming([temp]))
        assert done.returncode == 0, done.stdout + done.stderr + self._log_tail(temp)
        if not self.address:  # `ray start --head` writes the cluster's address here
            self.address = (temp / "ray_current_cluster").read_text().split()[0]
        return temp

    @staticmethod
    def _log_tail(temp: Path) -> str:
        logs = temp / "session_latest" / "logs"
        return "".join(
            f"\n--- {p.name}\n" + p.read_text(errors="replace")[-2000:]
            for p in sorted(logs.glob("raylet.*")) + sorted(logs.glob("gcs_server.*"))
        )

    def tasks_run(self, temp: Path, name: str) -> int:
        """How many tasks `name` the node with temp dir `temp` ran (its worker logs)."""
        marker = f":task_name:{name}\n"
        logs = (temp / "session_latest" / "logs").glob("worker-*.out")
        return sum(p.read_text(errors="replace").count(marker) for p in logs)

    def stop(self) -> None:
        _stop(_processes_naming(self.temps))


@pytest.fixture
def cluster(missing_tool: Callable[[str], NoReturn]) -> Iterator[LocalCluster]:
    try:
        import ray  # noqa: F401
    except ImportError:
        missing_tool('the ray extra is not installed (pip install -e ".[ray]")')
    if not Path("/proc/self/cmdline").exists():
        pytest.skip("needs Linux /proc to find the cluster's processes")
    env = {**os.environ, "RAY_AUTH_MODE": "disabled", "RERUN_ANALYTICS": "0"}
    env.pop("RAY_ADDRESS", None)
    local = LocalCluster(env)
    try:
        yield local
    finally:
        local.stop()
        survivors = _processes_naming(local.temps)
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
    cluster: LocalCluster, tmp_path: Path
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
