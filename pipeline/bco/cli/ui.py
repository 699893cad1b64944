"""Terminal output shared by the commands: progress bars and messages on stderr."""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

console = Console(stderr=True)


@contextlib.contextmanager
def progress_bar(description: str, total: int) -> Iterator[Callable[[int], None]]:
    """A progress bar on stderr (terminals only, so logs stay clean); yields advance(n)."""
    columns = (
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, disable=not console.is_terminal) as progress:
        task = progress.add_task(description, total=total)
        yield lambda n: progress.advance(task, n)


def info(message: str) -> None:
    console.print(message, highlight=False)


@contextlib.contextmanager
def sweep_progress(total: int) -> Iterator[Callable[[int, int, int], None]]:
    """A sweep's bar: cells finished of `total`, failed and running, time left; yields
    update(done, failed, running)."""
    columns = (
        TextColumn("[bold]sweep"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} failed, {task.fields[running]} running"),
        TimeRemainingColumn(),
    )
    with Progress(*columns, console=console, disable=not console.is_terminal) as progress:
        task = progress.add_task("sweep", total=total, failed=0, running=0)

        def update(done: int, failed: int, running: int) -> None:
            progress.update(task, completed=done + failed, failed=failed, running=running)

        yield update
