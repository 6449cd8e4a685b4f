"""A rich progress bar shared by the harness's long jobs (stderr, so --json stays clean)."""

from __future__ import annotations

from contextlib import contextmanager

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

stderr = Console(stderr=True)


@contextmanager
def progress_bar(description: str, total: int | None):
    """Yields ``update(done, info="", total=None)``: ``info`` shows in the bar's text, a
    ``total`` replaces the one given (for jobs that learn theirs once started)."""
    columns = [
        TextColumn("[bold]{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[info]}"),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    ]
    with Progress(*columns, console=stderr, transient=False) as progress:
        task = progress.add_task(description, total=total, info="")

        def update(done: int, info: str = "", total: int | None = None) -> None:
            progress.update(task, completed=done, info=info, total=total)

        yield update
