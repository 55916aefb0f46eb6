"""A progress bar for long commands (rich), on stderr so stdout stays parseable."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import ExitStack, contextmanager

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from phri_data.recorders.record import ProgressCallback


@contextmanager
def progress_bar(description: str, enabled: bool = True) -> Iterator[ProgressCallback]:
    """Yield a ``callback(done, total)`` that drives a bar (a no-op when disabled)."""
    if not enabled:
        yield lambda done, total: None
        return
    console = Console(stderr=True)
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
        transient=False,
    ) as bar:
        task_id = bar.add_task(description, total=None)

        def update(done: int, total: int) -> None:
            bar.update(task_id, completed=done, total=total)

        yield update


def deferred_progress_bar(stack: ExitStack, description: str, enabled: bool) -> ProgressCallback:
    """A ``callback(done, total)`` whose bar (entered on `stack`) starts at its first call:
    after the command's input checks, so a refused input prints its error line alone."""
    bars: list[ProgressCallback] = []

    def callback(done: int, total: int) -> None:
        if not bars:
            bars.append(stack.enter_context(progress_bar(description, enabled=enabled)))
        bars[0](done, total)

    return callback
