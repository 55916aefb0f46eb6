"""Executors: the same per-session tasks on a local process pool and on a real local Ray
cluster give byte-identical datasets and evaluations."""

from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from phri_data.errors import ConfigError, RegistryError
from phri_data.evaluators.evaluate import evaluate
from phri_data.executors import EXECUTORS, make_executor
from phri_data.recorders.config import RecordConfig
from phri_data.recorders.record import record_dataset


def _square(x: int) -> int:
    return x * x


def _tree(root: Path) -> dict[str, bytes]:
    return {
        p.relative_to(root).as_posix(): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file()
    }


CONFIG = RecordConfig(
    task="cup", learner="map", human="rational", sessions=3, seed=4, duration_s=2.0
)


def test_registry_names_and_bad_arguments() -> None:
    assert {"process", "ray"} <= set(EXECUTORS.names())
    with pytest.raises(RegistryError, match=r"valid: .*process"):
        make_executor("slurm", 2)
    with pytest.raises(ConfigError, match="--jobs"):
        make_executor("process", 0)


@pytest.mark.parametrize("jobs", [1, 2])
def test_process_executor_keeps_submission_order(jobs: int) -> None:
    assert list(make_executor("process", jobs).map_ordered(_square, [3, 1, 2])) == [9, 1, 4]


@pytest.mark.slow
def test_ray_record_and_evaluate_equal_process_bytes(tmp_path: Path) -> None:
    pytest.importorskip("ray")
    outs = {}
    for executor, jobs in (("process", 1), ("ray", 2)):
        ds = tmp_path / executor / "ds"
        record_dataset([CONFIG], ds, jobs=jobs, executor=executor)
        ev = tmp_path / executor / "ev"
        evaluate(ds, ["map", "none"], "replay", ev, jobs=jobs, executor=executor)
        outs[executor] = (_tree(ds), _tree(ev))
    assert outs["ray"][0] == outs["process"][0]
    ev_ray, ev_proc = outs["ray"][1], outs["process"][1]
    assert ev_ray.keys() == ev_proc.keys()
    for rel in ev_proc:  # report.md and evaluation.json name the input folder, which differs
        want = ev_proc[rel].replace(b"/process/", b"/ray/")
        if rel == "evaluation.json":
            ray_json, want_json = json.loads(ev_ray[rel]), json.loads(want)
            for doc in (ray_json, want_json):
                del doc["files"]["report.md"]
            assert ray_json == want_json
        else:
            assert ev_ray[rel] == want, rel


@pytest.mark.slow
def test_ray_import_equals_process_bytes(tmp_path: Path, shared_datasets: Path) -> None:
    pytest.importorskip("ray")
    from phri_data.importers.run import import_study

    trees = {}
    for executor, jobs in (("process", 1), ("ray", 2)):
        out = tmp_path / executor / "ds"
        import_study(
            "iact-corl2017",
            shared_datasets / "iact_corl2017",
            out,
            only=["corl2017-p00-*"],
            jobs=jobs,
            executor=executor,
        )
        trees[executor] = _tree(out)
    assert trees["ray"] == trees["process"]


CONFIG_SHORT = RecordConfig(
    task="cup", learner="none", human="rational", sessions=2, seed=1, duration_s=1.0
)


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.slow
def test_ray_joins_the_cluster_at_ray_address(tmp_path: Path) -> None:
    """`phri record --executor ray` joins a running cluster (`ray start --head`) through
    RAY_ADDRESS instead of starting its own (the head logs a driver with the command's pid),
    and the dataset equals the process executor's. A fresh process: Ray caches its
    authentication mode per process."""
    pytest.importorskip("ray")
    ray_cli = Path(sys.executable).with_name("ray")
    port = _free_port()
    temp = Path(tempfile.mkdtemp(prefix="ray", dir="/tmp"))  # short: Ray's socket paths
    env = {**os.environ, "RAY_AUTH_MODE": "disabled", "RERUN_ANALYTICS": "0"}
    start = [str(ray_cli), "start", "--head", "--port", str(port), "--num-cpus", "2"]
    start += ["--include-dashboard", "false", "--disable-usage-stats", "--temp-dir", str(temp)]
    subprocess.run(start, env=env, check=True, capture_output=True, timeout=120)
    args = ["record", "--task", "cup", "--learner", "none", "--sessions", "2", "--seed", "1"]
    args += ["--duration", "1", "--quiet", "--jobs", "2"]
    try:
        proc = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "phri_data.cli.main",
                *args,
                "--executor",
                "ray",
                "--out",
                str(tmp_path / "ray" / "ds"),
            ],
            env={**env, "RAY_ADDRESS": f"127.0.0.1:{port}"},
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
        )
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        logs = temp / "session_latest" / "logs"
        assert list(logs.glob(f"python-core-driver-*_{proc.pid}.log")), "it did not join"
    finally:
        subprocess.run([str(ray_cli), "stop", "--force"], env=env, capture_output=True, timeout=120)
        shutil.rmtree(temp, ignore_errors=True)
    record_dataset([CONFIG_SHORT], tmp_path / "process" / "ds", jobs=1, executor="process")
    assert _tree(tmp_path / "ray" / "ds") == _tree(tmp_path / "process" / "ds")


@pytest.mark.parametrize("command", ["record", "evaluate", "import"])
def test_unknown_executor_is_one_line_before_any_work(
    command: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from phri_data.cli.main import main

    out = tmp_path / "out"
    args = {
        "record": ["record", "--task", "cup", "--out", str(out)],
        "evaluate": ["evaluate", str(tmp_path), "--out", str(out)],
        "import": ["import", "iact-corl2017", str(tmp_path), "--out", str(out)],
    }[command]
    capsys.readouterr()
    assert main([*args, "--executor", "dask", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "unknown executor 'dask'; valid: process, ray" in err, err
    assert not out.exists()
