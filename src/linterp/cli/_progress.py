"""The transient progress bar of the long commands (``tune`` and its searches)."""

from __future__ import annotations

import contextlib


@contextlib.contextmanager
def progress_bar(show: bool, description: str, total: int, unit: str = "sims"):
    """A ``progress(k)`` callback drawing a transient bar of ``total`` ``unit``, or None
    when not shown."""
    if not show:
        yield None
        return
    from rich.console import Console

    # on stderr, the stream `shows` found to be a terminal: the summaries go to stdout, so
    # a redirected stdout never holds a bar's last frame glued to the next line
    console = Console(stderr=True)
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TaskProgressColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    # redrawn 4 times a second; the count (and with it rate and ETA) moves inside chunks,
    # several times a second (linterp.tuning.progress), from a helper thread for loky
    # workers: rich's Progress is thread-safe
    with Progress(
        "[progress.description]{task.description}",
        BarColumn(),
        MofNCompleteColumn(),
        TaskProgressColumn(),
        "{task.fields[rate]}",
        TimeElapsedColumn(),
        "ETA",
        TimeRemainingColumn(),
        transient=True,
        refresh_per_second=4,
        console=console,
    ) as bar:
        task = bar.add_task(description, total=total, rate="")

        def update(k: int) -> None:
            speed = bar.tasks[0].speed
            bar.update(task, completed=k, rate=f"{speed:.0f} {unit}/s" if speed else "")

        yield update
