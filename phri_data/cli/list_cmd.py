"""`phri list tasks|humans|learners|profiles`."""

from __future__ import annotations

import typer

from phri_data.errors import ConfigError

HELP = """List registered plug-ins.

Example: phri list learners
"""

KINDS = ("tasks", "humans", "learners", "profiles")


def list_plugins(
    kind: str = typer.Argument(..., help="tasks, humans, learners or profiles (learner profiles)"),
) -> None:
    """Print one registered name per line with a one-line description."""
    from phri_data.plugins import describe_plugins

    if kind not in KINDS:
        raise ConfigError(f"cannot list {kind!r}; choose one of: {', '.join(KINDS)}")
    for name, summary in describe_plugins(kind):
        typer.echo(f"{name:14s} {summary}")
