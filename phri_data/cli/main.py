"""The `phri` command: thin typed commands; all logic lives in the subpackages.

Every `PhriDataError` (and every usage error) becomes one line on stderr and exit status 2;
anything else is a bug and keeps its traceback.
"""

from __future__ import annotations

import importlib.abc
import os
import sys
from collections.abc import Sequence
from types import ModuleType

import typer

from phri_data.cli import (
    calibrate_cmd,
    dataset_cmd,
    demo_cmd,
    evaluate_cmd,
    experiment_cmd,
    import_cmd,
    list_cmd,
    record_cmd,
    view_cmd,
)
from phri_data.errors import PhriDataError

app = typer.Typer(
    name="phri",
    help="Record, replay-evaluate and browse physical human-robot interaction sessions.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # plain click help: typer's rich formatter imports rich, pygments
    context_settings={"max_content_width": 120},  # examples on one line where the terminal is
)
app.command("record", help=record_cmd.HELP)(record_cmd.record)
app.command("list", help=list_cmd.HELP)(list_cmd.list_plugins)
app.command("demo", help=demo_cmd.HELP)(demo_cmd.demo)
app.command("evaluate", help=evaluate_cmd.HELP)(evaluate_cmd.evaluate)
app.command("view", help=view_cmd.HELP)(view_cmd.view)
app.command("import", help=import_cmd.HELP)(import_cmd.import_logs)
app.command("calibrate", help=calibrate_cmd.HELP)(calibrate_cmd.calibrate)
app.command("experiment", help=experiment_cmd.HELP)(experiment_cmd.experiment)
app.add_typer(dataset_cmd.app, name="dataset", help=dataset_cmd.HELP)


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status."""
    _single_threaded_blas()
    args = list(sys.argv[1:] if argv is None else argv)
    if argv is None and args[:1] == ["view"]:
        _without_pandas()
    try:
        if len(args) == 2 and args[0] == "list" and args[1] in list_cmd.KINDS:
            # typer would build a pydantic TypeAdapter for KIND first: importing pydantic is
            # half of what `phri list` costs; other argument lists (--help, a bad kind) go
            # through typer
            return _list_plugins(args[1])
        result = app(args, standalone_mode=False, prog_name="phri")
    except typer.Exit as done:
        return int(done.exit_code)
    except typer.Abort:
        print("phri: aborted", file=sys.stderr)
        return 130
    except PhriDataError as err:
        print(f"phri: error: {_one_line(str(err))}", file=sys.stderr)
        return 2
    except typer.TyperException as err:
        format_message = getattr(err, "format_message", None)
        message = format_message() if callable(format_message) else str(err)
        print(f"phri: error: {_one_line(str(message))}{_bad_input(err)}", file=sys.stderr)
        return 2
    return int(result) if isinstance(result, int) else 0


def _list_plugins(kind: str) -> int:
    """`phri list KIND` without typer; a reader that closed the pipe (``phri list learners |
    head -1``) ends it quietly with status 1, as click does for the other commands."""
    try:
        list_cmd.list_plugins(kind)
        sys.stdout.flush()
    except BrokenPipeError:
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # no error at exit
        return 1
    return 0


def _single_threaded_blas() -> None:
    """One BLAS thread per process (unless the user set one): work is parallel across sessions
    (--jobs), and a second BLAS thread only spins in the planner's small solves, doubling CPU
    time for no wall-time gain. Worker processes inherit the setting."""
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ.setdefault(var, "1")


def _without_pandas() -> None:
    """`phri view` never uses pandas, but pyarrow imports it on its first `pa.array` call
    (which every rerun-sdk batch goes through) only to ask whether the input is a pandas
    object: 0.2 s, an eighth of the command. `_NoPandas` makes the import fail as on a machine
    without pandas, which pyarrow and rerun-sdk handle. (``sys.modules["pandas"] = None``
    does not: pyarrow's compiled import then returns None, and rerun-sdk drops the batch.)
    Only in the console script's own process (a caller of ``main([...])`` keeps its pandas),
    and not once pandas is imported."""
    if "pandas" not in sys.modules:
        sys.meta_path.insert(0, _NoPandas())


class _NoPandas(importlib.abc.MetaPathFinder):
    """Import finder that reports pandas as not installed."""

    def find_spec(
        self, fullname: str, path: Sequence[str] | None, target: ModuleType | None = None
    ) -> None:
        if fullname.partition(".")[0] == "pandas":
            raise ModuleNotFoundError(f"No module named {fullname!r}", name=fullname)
        return None


def _bad_input(err: Exception) -> str:
    """``", got 'abc'"`` when typer's type conversion (pydantic) refused a value: its own
    message ("Input should be a valid integer ...") does not say which value."""
    errors = getattr(err.__cause__, "errors", None)
    if not callable(errors):
        return ""
    try:
        inputs = [e["input"] for e in errors() if "input" in e]
    except (TypeError, KeyError):
        return ""
    return f", got {inputs[0]!r}" if inputs else ""


def _one_line(message: str) -> str:
    return " ".join(message.split())


if __name__ == "__main__":
    sys.exit(main())
