"""Ray nodes on this machine, started with the ``ray`` CLI: a head (``ray start --head``) and
nodes joining it (``ray start --address HEAD``), to run ``--executor ray`` across nodes
(RAY_ADDRESS = `LocalRayCluster.address`) in the tests and benchmarks.

Each node has its own short private ``--temp-dir`` (Ray's socket paths are limited to ~107
characters), so a node's worker logs tell which tasks it ran (Ray marks each task in its
worker's stdout with ``:task_name:NAME``). `LocalRayCluster.stop` stops exactly the processes
that name those folders and their descendants (never ``ray stop``, which would stop every Ray
on the machine). Linux only: processes are found through /proc.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Final

OBJECT_STORE_BYTES: Final = 100 * 2**20
"""Each node's object store: small, the tasks pass configs and summaries only."""


class LocalRayCluster:
    """Ray nodes on this machine, one private temp dir each (module docstring)."""

    def __init__(self, env: dict[str, str]) -> None:
        self.env = env
        self.ray = str(Path(sys.executable).with_name("ray"))
        self.temps: list[Path] = []
        self.address = ""

    def add_node(self, cpus: int) -> Path:
        """Start the head (first call) or a node joining it, with `cpus` CPUs; its temp dir.
        RuntimeError with Ray's output when it does not start (after one retry)."""
        temp = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))  # short: socket path limit
        self.temps.append(temp)
        cmd = [self.ray, "start", "--num-cpus", str(cpus), "--temp-dir", str(temp)]
        cmd += ["--object-store-memory", str(OBJECT_STORE_BYTES), "--disable-usage-stats"]
        if self.address:
            cmd += ["--address", self.address]
        else:
            cmd += ["--head", "--port", "0", "--include-dashboard", "false"]
            cmd += ["--dashboard-port", str(_free_port())]
        for _attempt in range(2):  # Ray gives a node 30 s to register: one retry under load
            done = subprocess.run(cmd, env=self.env, capture_output=True, text=True, timeout=120)
            if done.returncode == 0:
                break
            stop_processes(processes_naming([temp]))
        if done.returncode != 0:
            raise RuntimeError(f"ray start failed: {done.stdout}{done.stderr}{_log_tail(temp)}")
        if not self.address:  # `ray start --head` writes the cluster's address here
            self.address = (temp / "ray_current_cluster").read_text().split()[0]
        return temp

    def tasks_run(self, temp: Path, name: str) -> int:
        """How many tasks `name` the node with temp dir `temp` ran (its worker logs)."""
        marker = f":task_name:{name}\n"
        logs = (temp / "session_latest" / "logs").glob("worker-*.out")
        return sum(p.read_text(errors="replace").count(marker) for p in logs)

    def stop(self) -> None:
        """Stop every process of these nodes (their temp dirs stay for the caller)."""
        stop_processes(processes_naming(self.temps))


def processes_naming(folders: list[Path]) -> set[int]:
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


def stop_processes(pids: set[int], grace_s: float = 5.0) -> None:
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


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state != "Z"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _log_tail(temp: Path) -> str:
    logs = temp / "session_latest" / "logs"
    return "".join(
        f"\n--- {p.name}\n" + p.read_text(errors="replace")[-2000:]
        for p in sorted(logs.glob("raylet.*")) + sorted(logs.glob("gcs_server.*"))
    )
