"""Executors: the same per-session tasks on a local process pool and on a real local Ray
cluster give byte-identical datasets and evaluations; a RAY_ADDRESS nothing listens on is a
one-line error at once. Joining a running cluster of two nodes: tests/e2e/test_ray_nodes.py."""

from __future__ import annotations

import json
import re
import socket
import time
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


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize(
    ("address", "message"),
    [
        ("nonsense", "RAY_ADDRESS='nonsense' is not HOST:PORT"),
        ("10.0.0.5:99999", "is not HOST:PORT"),
        ("ray://:6379", "is not HOST:PORT"),
        ("127.0.0.1:{port}", "cannot reach the Ray cluster at RAY_ADDRESS=127.0.0.1:{port}"),
    ],
)
def test_ray_address_nothing_listens_on_is_a_config_error_at_once(
    address: str, message: str
) -> None:
    from phri_data.executors import check_ray_address

    port = _free_port()  # closed again: nothing listens on it
    address, message = address.format(port=port), message.format(port=port)
    with pytest.raises(ConfigError, match=re.escape(message)):
        check_ray_address(address, timeout_s=2.0)
    check_ray_address("auto")  # left to Ray
    check_ray_address("local")


def test_ray_address_local_means_a_private_local_ray(monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("ray")
    from phri_data.executors import RayExecutor

    monkeypatch.setenv("RAY_ADDRESS", "local")
    assert RayExecutor(2).address is None
    address = f"127.0.0.1:{_free_port()}"
    monkeypatch.setenv("RAY_ADDRESS", f" {address} ")
    with pytest.raises(ConfigError, match=re.escape(f"RAY_ADDRESS={address}: ")):
        RayExecutor(2)  # probed when made: before any output is written


def test_record_on_an_unreachable_ray_address_is_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("ray")
    from phri_data.cli.main import main

    address = f"127.0.0.1:{_free_port()}"
    monkeypatch.setenv("RAY_ADDRESS", address)
    out = tmp_path / "out"
    capsys.readouterr()
    started = time.monotonic()
    code = main(["record", "--task", "cup", "--executor", "ray", "--quiet", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and f"RAY_ADDRESS={address}" in err, err
    assert time.monotonic() - started < 30  # Ray alone would retry for ~13 min
    assert not out.exists()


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
