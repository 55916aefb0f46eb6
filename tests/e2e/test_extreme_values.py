"""Every numeric flag and KEY=VALUE parameter of every command survives extreme values.

The flags are read from the click command tree (`typer.main.get_command`), the KEY=VALUE keys
from the registries (`HumanParams` fields, `learner_settings` of every registered learner), so a
new flag, human parameter or learner setting is covered without editing this file; a new
command or KEY=VALUE option without a base command line here fails `test_every_flag_has_a_base`.

Each value must either be refused — exit status 2, one line on stderr naming the flag (or key)
and the value, nothing written — or run to exit status 0, with no warning, within
`MEMORY_BOUND` bytes of address space above the test process's own and `TIME_BOUND_S` seconds
(the other flags make a legal run tiny: a 2 s session, a one-session dataset). Runs are
in-process (`main(argv)`); one subprocess runs the reported `--duration 1e9` case.
"""

from __future__ import annotations

import contextlib
import dataclasses
import io
import math
import os
import resource
import signal
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
import typer
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from phri_data.cli.main import app, main
from phri_data.humans.params import HumanParams
from phri_data.humans.teacher import TeacherParams
from phri_data.learners import LEARNERS
from phri_data.learners.factory import learner_settings

VALUES = (
    "0",
    "-1",
    "nan",
    "inf",
    "-inf",
    "1e9",
    "1000000000",
    "1e300",
    str(2**63),
    "1e-300",
    "abc",
    "",
)
"""Zero, negative, NaN, ±inf, huge (float and integer spellings, 2**63), tiny, non-numbers."""

MEMORY_BOUND = 2 * 2**30
"""Address space (bytes) a legal run may add to this process: a 2 s session needs ~50 MB."""

TIME_BOUND_S = 60
"""Wall time a legal run may take (a 2 s session takes ~0.3 s; generous for a loaded machine)."""

CHEAP = {"hierarchical": ("n_iterations=1", "rollouts_per_iteration=2")}
"""Learner settings that make a legal run tiny (PoWER's 240 rollouts in `reset` take ~1 s)."""

SESSION_S = "2"
"""Simulated seconds of a legal `record` run: long enough for one correction on cup."""

FEEDBACK_PROTOCOL = "corrections+comparisons:1+estop+demonstration:1"
"""The protocol of a `record` run: one of every kind, so that every teacher setting applies."""

OBJECTIVE_TASK, COLLABORATIVE_TASK, SEQUENTIAL_TASK = "cup", "transport", "tabletop"
SHARED_DATASETS = Path(
    os.environ.get(
        "PHRI_SHARED_DATASETS", Path(__file__).resolve().parents[2].parent / "shared/datasets"
    )
)
"""The study logs (as in tests/conftest.py): `calibrate` needs an imported study."""


@dataclass(frozen=True)
class Fixtures:
    dataset: Path
    mcap: Path
    study: Path
    imported: Path | None
    """One CoRL 2017 participant's cup sessions (A and B), None without the study logs."""


@dataclass(frozen=True)
class Outcome:
    code: int
    out: str
    err: str


def _commands() -> Iterator[tuple[tuple[str, ...], Any]]:
    def walk(cmd: Any, path: tuple[str, ...]) -> Iterator[tuple[tuple[str, ...], Any]]:
        if hasattr(cmd, "commands"):  # a group (typer vendors its own click)
            for name, sub in sorted(cmd.commands.items()):
                yield from walk(sub, (*path, name))
        else:
            yield path, cmd

    yield from walk(typer.main.get_command(app), ())


def _annotation(param: Any) -> object:
    return param.type_descriptor.annotation


def numeric_flags() -> list[tuple[tuple[str, ...], str]]:
    """(command path, option) for every int or float option and argument."""
    return [
        (path, param.opts[0])
        for path, cmd in _commands()
        for param in cmd.params
        if _annotation(param) in (int, float)
    ]


def key_value_flags() -> list[tuple[tuple[str, ...], str]]:
    """(command path, option) for every repeatable KEY=VALUE option."""
    return [
        (path, param.opts[0])
        for path, cmd in _commands()
        for param in cmd.params
        if param.param_type_name == "option" and param.multiple and "=VALUE" in (param.help or "")
    ]


def _applies(learner: str) -> str:
    """A task the learner runs on."""
    probe = LEARNERS.get(learner)()
    kinds = {"objective": OBJECTIVE_TASK, "collaborative": COLLABORATIVE_TASK}
    kinds["sequential"] = SEQUENTIAL_TASK
    return next(task for kind, task in kinds.items() if probe.applies_to(kind))


def key_value_cases() -> list[tuple[tuple[str, ...], str, str, str]]:
    """(command, option, learner or "", key) for every key every KEY=VALUE option takes."""
    cases = []
    for path, option in key_value_flags():
        if option == "--human-param":
            cases += [(path, option, "", f.name) for f in dataclasses.fields(HumanParams)]
        elif option == "--teacher-param":
            cases += [(path, option, "", f.name) for f in dataclasses.fields(TeacherParams)]
        elif option == "--learner-param":
            cases += [
                (path, option, name, key)
                for name in LEARNERS.names()
                for key in learner_settings(name)
            ]
        else:
            cases.append((path, option, "?", "?"))  # no key source: fails below
    return cases


def base_argv(path: tuple[str, ...], work: Path, fx: Fixtures, learner: str = "") -> list[str]:
    """A command line of `path` whose legal run is tiny; every output goes inside `work`."""
    out = str(work / "out")
    task = _applies(learner) if learner else OBJECTIVE_TASK
    learner_args = ["--learner", learner] if learner else []
    evaluate_learners = learner or "none"
    bases: dict[tuple[str, ...], list[str]] = {
        ("record",): ["record", "--task", task, *learner_args, "--duration", SESSION_S],
        ("evaluate",): ["evaluate", str(fx.dataset), "--learners", evaluate_learners],
        ("import",): ["import", "iact-corl2017", str(fx.study)],
        ("demo",): ["demo", "--no-check", "--jobs", "1", "--study-logs", str(fx.study)],
        ("view",): ["view", str(fx.mcap), "--save", str(work / "view.rrd")],
        ("dataset", "sql"): ["dataset", "sql", str(fx.dataset), "SELECT session_id FROM sessions"],
        ("experiment",): [
            "experiment",
            *("--tasks", "cup", "--participants", "1", "--queries", "1", "--max-events", "1"),
            *("--duration", SESSION_S, "--jobs", "1"),
        ],
        ("calibrate",): [
            "calibrate",
            str(fx.imported),
            *("--tasks", "cup", "--fit", "max_force_N,max_torque_Nm", "--participants", "1"),
            *("--popsize", "2", "--budget", "12", "--jobs", "1"),
        ],
    }
    argv = bases[path]
    if path == ("record",):
        for setting in CHEAP.get(learner, ()):
            argv = [*argv, "--learner-param", setting]
    if path in {
        ("record",),
        ("evaluate",),
        ("import",),
        ("demo",),
        ("calibrate",),
        ("experiment",),
    }:
        argv = [*argv, "--out", out, "--quiet"]
    return argv


def without(argv: list[str], option: str) -> list[str]:
    """argv minus `option` and its value (the flag under test is then given once)."""
    if option not in argv:
        return argv
    i = argv.index(option)
    return argv[:i] + argv[i + 2 :]


@contextlib.contextmanager
def address_space_limit(extra: int) -> Iterator[None]:
    """RLIMIT_AS = this process's current size + `extra` bytes, restored afterwards."""
    with open("/proc/self/statm") as f:
        current = int(f.read().split()[0]) * resource.getpagesize()
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = current + extra
    if hard != resource.RLIM_INFINITY:
        limit = min(limit, hard)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    try:
        yield
    finally:
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


class TooSlowError(Exception):
    """A legal run took longer than TIME_BOUND_S."""


@contextlib.contextmanager
def time_limit(seconds: int) -> Iterator[None]:
    """Raise TooSlowError in the main thread after `seconds` (SIGALRM)."""

    def expire(signum: int, frame: object) -> None:
        raise TooSlowError(f"still running after {seconds} s")

    previous = signal.signal(signal.SIGALRM, expire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def run(argv: list[str]) -> Outcome:
    """`phri ARGV` in-process under the memory and time bounds; an exception (a traceback,
    MemoryError, TooSlowError) propagates and fails the test."""
    out, err = io.StringIO(), io.StringIO()
    with (
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
        address_space_limit(MEMORY_BOUND),
        time_limit(TIME_BOUND_S),
    ):
        code = main(argv)
    return Outcome(code, out.getvalue(), err.getvalue())


def value_forms(value: str) -> set[str]:
    """Ways an error message may spell `value` (1e9 -> 1e9, 1e+09, 1000000000, 1000000000.0)."""
    if value == "":
        return {"''", '""'}
    forms = {value}
    try:
        number = float(value)
    except ValueError:
        return forms
    forms |= {repr(number), f"{number:g}", str(number)}
    if math.isfinite(number) and number.is_integer():
        forms.add(str(int(number)))
    return forms


def check(outcome: Outcome, work: Path, names: tuple[str, ...], value: str) -> None:
    """Refused (exit 2, one line naming `names` and `value`, `work` empty) or a legal run.

    A KEY=VALUE error may name the value as ``KEY=VALUE`` (``'mu='`` for an empty one)."""
    lines = outcome.err.strip().splitlines()
    what = f"{' '.join(names)} = {value!r}: exit {outcome.code}, stderr {outcome.err!r}"
    assert "Traceback" not in outcome.err, what
    if outcome.code == 0:
        assert not any("Warning" in line for line in lines), what
        return
    assert outcome.code == 2, what
    assert len(lines) == 1 and lines[0].startswith("phri: error: "), what
    for name in names:
        assert name in lines[0], f"error does not name {name}: {what}"
    forms = value_forms(value) | {f"{names[-1]}={value}"}
    assert any(form in lines[0] for form in forms), f"no value in {what}"
    written = sorted(p.relative_to(work).as_posix() for p in work.rglob("*"))
    assert not written, f"refused, yet wrote {written[:5]}: {what}"


@pytest.fixture(scope="session")  # once per xdist worker, which share this file
def fx(tmp_path_factory: pytest.TempPathFactory) -> Fixtures:
    root = tmp_path_factory.mktemp("extreme")
    dataset = root / "ds"
    args = ["record", "--task", OBJECTIVE_TASK, "--duration", SESSION_S, "--quiet"]
    assert main([*args, "--out", str(dataset)]) == 0
    study = root / "study"
    study.mkdir()
    imported = None
    if (SHARED_DATASETS / "iact_corl2017").is_dir():
        imported = root / "imported"
        only = "corl2017-p00-cup-A1,corl2017-p00-cup-B1"
        args = ["import", "iact-corl2017", str(SHARED_DATASETS / "iact_corl2017"), "--only", only]
        assert main([*args, "--out", str(imported), "--quiet"]) == 0
    mcap = next((dataset / "sessions").glob("*.mcap"))
    return Fixtures(dataset=dataset, mcap=mcap, study=study, imported=imported)


NUMERIC = numeric_flags()
KEY_VALUE = key_value_cases()


def test_flags_are_found() -> None:
    """The enumeration sees the flags this test was written against (it cannot pass vacuously)."""
    found = {(" ".join(p), o) for p, o in NUMERIC}
    assert {("record", "--duration"), ("record", "--seed"), ("view", "--web-port")} <= found
    assert {("dataset sql", "--limit"), ("demo", "--sessions"), ("evaluate", "--jobs")} <= found
    keys = {(" ".join(p), o, lrn, k) for p, o, lrn, k in KEY_VALUE}
    assert ("record", "--human-param", "", "max_force_N") in keys
    assert ("evaluate", "--learner-param", "map", "mu") in keys
    assert ("record", "--learner-param", "gp-q", "budget") in keys


def test_every_flag_has_a_base(fx: Fixtures, tmp_path: Path) -> None:
    """Every command with a numeric or KEY=VALUE flag has a base command line that runs."""
    for path in sorted({p for p, _ in NUMERIC} | {p for p, *_ in KEY_VALUE}):
        base_argv(path, tmp_path, fx)  # KeyError: add the command to base_argv
    assert ("?", "?") not in {(lrn, k) for *_, lrn, k in KEY_VALUE}, "KEY=VALUE option without keys"


def test_help_states_the_limits_and_an_example(capsys: pytest.CaptureFixture[str]) -> None:
    """Every numeric flag's help gives its range (or typer shows min/max); KEY=VALUE flags say
    values are range-checked; every command's --help still has a real example."""
    for path, cmd in _commands():
        for param in cmd.params:
            text = param.help or ""
            if _annotation(param) in (int, float):
                ranged = "≤" in text or param.max is not None
                assert ranged, f"phri {' '.join(path)} {param.opts[0]}: no range in {text!r}"
            elif param.param_type_name == "option" and "=VALUE" in text:
                assert "range" in text, f"phri {' '.join(path)} {param.opts[0]}: {text!r}"
        assert main([*path, "--help"]) == 0
        shown = capsys.readouterr().out
        assert "Example" in shown and f"phri {' '.join(path)}" in shown, path


@pytest.mark.parametrize("value", VALUES)
@pytest.mark.parametrize(
    ("path", "option"), NUMERIC, ids=[" ".join(p) + " " + o for p, o in NUMERIC]
)
def test_numeric_flag(
    fx: Fixtures, tmp_path: Path, path: tuple[str, ...], option: str, value: str
) -> None:
    if path == ("calibrate",) and fx.imported is None:
        pytest.skip(f"study logs not found under {SHARED_DATASETS}")
    work = tmp_path / "work"
    work.mkdir()
    argv = [*without(base_argv(path, work, fx), option), option, value]
    check(run(argv), work, (option,), value)


def _key_value_argv(
    path: tuple[str, ...], option: str, learner: str, key: str, value: str, work: Path, fx: Fixtures
) -> list[str]:
    setting = f"{learner}.{key}" if path == ("evaluate",) else key
    protocol = ["--protocol", FEEDBACK_PROTOCOL] if option == "--teacher-param" else []
    return [*base_argv(path, work, fx, learner), *protocol, option, f"{setting}={value}"]


@pytest.mark.parametrize("value", VALUES)
@pytest.mark.parametrize(
    ("path", "option", "learner", "key"),
    KEY_VALUE,
    ids=[f"{' '.join(p)} {o} {lrn}.{k}".replace(" .", " ") for p, o, lrn, k in KEY_VALUE],
)
def test_key_value(
    fx: Fixtures,
    tmp_path: Path,
    path: tuple[str, ...],
    option: str,
    learner: str,
    key: str,
    value: str,
) -> None:
    work = tmp_path / "work"
    work.mkdir()
    argv = _key_value_argv(path, option, learner, key, value, work, fx)
    check(run(argv), work, (key,), value)


TARGETS = [(p, o, "", "") for p, o in NUMERIC] + KEY_VALUE


@settings(
    max_examples=150,
    derandomize=True,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
@given(target=st.sampled_from(TARGETS), number=st.floats())
def test_random_floats(
    fx: Fixtures, target: tuple[tuple[str, ...], str, str, str], number: float
) -> None:
    """A fixed-seed sweep of floats (subnormal, huge, negative zero, ...) over every target."""
    path, option, learner, key = target
    value = repr(number)
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        if key:
            argv = _key_value_argv(path, option, learner, key, value, work, fx)
            names: tuple[str, ...] = (key,)
        else:
            argv = [*without(base_argv(path, work, fx), option), option, value]
            names = (option,)
        check(run(argv), work, names, value)


def test_huge_duration_as_the_console_script(tmp_path: Path) -> None:
    """The reported case, end to end in a fresh process under a hard 4 GiB address-space limit."""

    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (4 * 2**30, 4 * 2**30))

    out = tmp_path / "out"
    args = ["record", "--task", "cup", "--sessions", "1", "--duration", "1e9", "--out", str(out)]
    proc = subprocess.run(
        [sys.executable, "-m", "phri_data.cli.main", *args],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        preexec_fn=limit,
    )
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.count("\n") == 1, proc.stderr
    assert proc.stderr.startswith("phri: error: --duration") and "1000000000" in proc.stderr
    assert not out.exists()
