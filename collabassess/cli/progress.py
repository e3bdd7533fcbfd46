"""A progress bar on stderr for long commands; silent when stderr is not a terminal."""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager

__all__ = ["ProgressCallback", "progress_bar"]

ProgressCallback = Callable[[int, int, str], None]


#: A bar appears only once the work has taken this long (short commands stay quiet).
SHOW_AFTER_SECONDS = 1.0


@contextmanager
def progress_bar(description: str, *, quiet: bool = False) -> Iterator[ProgressCallback]:
    """Yield ``update(done, total, label)``; draws with rich only on an interactive stderr.

    Nothing is drawn before SHOW_AFTER_SECONDS have passed, so quick work
    never flickers a bar; the bar is cleared when the work ends.
    """
    if quiet or not sys.stderr.isatty():
        yield lambda done, total, label: None
        return
    import time

    from rich.console import Console
    from rich.progress import Progress, TaskID

    bar = Progress(console=Console(file=sys.stderr), transient=True)
    start = time.monotonic()
    task: list[TaskID] = []

    def update(done: int, total: int, label: str) -> None:
        if not task:
            if time.monotonic() - start < SHOW_AFTER_SECONDS:
                return
            bar.start()
            task.append(bar.add_task(description, total=None))
        bar.update(task[0], completed=done, total=total, description=f"{description} {label}")

    try:
        yield update
    finally:
        if task:
            bar.stop()
