"""`phri --help` and `phri list` start fast: they import none of the heavy packages (the
registries hold built-ins by ``module:attribute`` reference with their summary), the summaries
they print are the plug-ins' own, and a reference is imported only on its first ``get``.

The 0.3 s target itself is shown by ``benchmarks/cli_startup.py``; here only a generous bound
(1 s, best of 3) guards against an eager import creeping back."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from phri_data.errors import RegistryError
from phri_data.humans import HUMANS, PRESETS, RationalHuman
from phri_data.learners import LEARNERS
from phri_data.learners.profiles import PROFILES
from phri_data.registry import Registry
from phri_data.tasks import TASKS, task_summary

HEAVY = (
    *("mujoco", "scipy", "pinocchio", "rerun", "pyarrow", "pandas", "crocoddyl", "filterpy"),
    "rich",  # typer's rich help formatter (the help is plain click text)
)
TYPER_COERCION = "pydantic"
"""typer builds a pydantic TypeAdapter per parameter of a subcommand it parses (a
subcommand's --help too); `phri --help` and `phri list KIND` need none."""
COMMANDS = (
    ("--help",),
    ("list", "learners"),
    ("list", "tasks"),
    ("list", "humans"),
    ("list", "profiles"),
    ("record", "--help"),
    ("view", "--help"),
)
BOUND_S = 1.0

_PROBE = """
import contextlib, io, json, sys
from phri_data.cli.main import main
with contextlib.redirect_stdout(io.StringIO()):
    code = main(sys.argv[1:])
print(json.dumps([code, sorted(m for m in {heavy} if m in sys.modules)]))
"""


def _env() -> dict[str, str]:
    return {**os.environ, "RERUN_ANALYTICS": "0"}


@pytest.mark.parametrize("args", COMMANDS, ids=" ".join)
def test_help_and_list_import_no_heavy_package(args: tuple[str, ...]) -> None:
    lean = args in (("--help",),) or args[0] == "list"
    probe = _PROBE.format(heavy=repr((*HEAVY, TYPER_COERCION) if lean else HEAVY))
    out = subprocess.run(
        [sys.executable, "-c", probe, *args],
        capture_output=True,
        text=True,
        env=_env(),
        check=True,
        timeout=120,
    )
    code, heavy = json.loads(out.stdout.strip().splitlines()[-1])
    assert code == 0
    assert heavy == [], f"phri {' '.join(args)} imported {heavy}"


def test_help_and_list_answer_well_within_a_second() -> None:
    for args in (("--help",), ("list", "learners")):
        best = min(_wall_s([sys.executable, "-m", "phri_data.cli.main", *args]) for _ in range(3))
        assert best < BOUND_S, f"phri {' '.join(args)}: {best:.2f} s"


def _wall_s(command: list[str]) -> float:
    start = time.perf_counter()
    subprocess.run(command, capture_output=True, env=_env(), check=True, timeout=120)
    return time.perf_counter() - start


def test_list_prints_the_plug_ins_own_summaries(capsys: pytest.CaptureFixture[str]) -> None:
    """The summaries registered with the built-ins are what the loaded plug-ins say."""
    from phri_data.cli.main import main

    for name in TASKS.names():
        assert TASKS.summary(name) == task_summary(TASKS.get(name)), name
    assert main(["list", "tasks"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert "cup            objective: features efficiency, cup; θ* = [1.0, 1.0]" in lines
    assert len(lines) == len(TASKS.names())
    assert sorted(HUMANS.names()) == sorted(name for name, _ in PRESETS)
    for name, params in PRESETS:
        human = HUMANS.get(name)()
        assert isinstance(human, RationalHuman) and human.name == name
        assert human.params == params
    for name in LEARNERS.names():
        assert getattr(LEARNERS.get(name), "name", name) == name
    for name in PROFILES.names():
        profile = PROFILES.get(name)
        assert profile.name == name and PROFILES.summary(name) == profile.summary, name


@pytest.mark.parametrize("kind", ["tasks", "humans", "learners", "profiles"])
def test_list_prints_what_the_typer_command_prints(
    kind: str, capsys: pytest.CaptureFixture[str]
) -> None:
    """`phri list KIND` skips typer's parsing (main's shortcut); the same command through the
    typer app prints the same lines."""
    from phri_data.cli.main import app, main

    assert main(["list", kind]) == 0
    direct = capsys.readouterr().out
    app(["list", kind], standalone_mode=False, prog_name="phri")
    assert capsys.readouterr().out == direct and direct


def test_a_reference_is_imported_on_its_first_get_only(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    module = "phri_lazy_probe_module"
    (tmp_path / f"{module}.py").write_text('"""Probe."""\n\nVALUE = object()\n')
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.delitem(sys.modules, module, raising=False)
    registry: Registry[object] = Registry("probe")
    registry.register("lazy", f"{module}:VALUE", summary="a lazily imported probe")
    assert registry.names() == ["lazy"] and "lazy" in registry
    assert registry.summary("lazy") == "a lazily imported probe"
    assert module not in sys.modules
    value = registry.get("lazy")
    assert module in sys.modules and value is sys.modules[module].VALUE  # type: ignore[attr-defined]
    assert registry.get("lazy") is value
    with pytest.raises(RegistryError, match="already registered"):
        registry.register("lazy", value)
    with pytest.raises(RegistryError, match="not 'module:attribute'"):
        registry.register("bad", "no-colon-here")
    registry.register("documented", Registry)
    assert registry.summary("documented").startswith("A name -> plug-in mapping")
