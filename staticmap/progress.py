"""Progress for the stages that have no steps to count (scoring a map by its labels): a
spinner with the elapsed time on a terminal, gone when the stage ends.

Counted stages use tqdm bars; these would otherwise sit silent for seconds. Off a terminal
(a log file, a pipe, the tests) nothing is drawn.
"""

from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator


@contextmanager
def working(description: str, enabled: bool = True, console=None) -> Iterator[None]:
    """Show ``description`` with a spinner and the elapsed time while the block runs.

    ``console``: a rich Console (default: stderr's, as the log lines)."""
    if not enabled:
        yield
        return
    from rich.console import Console
    from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn

    console = console or Console(stderr=True)
    if not console.is_terminal:
        yield
        return
    columns = (SpinnerColumn(), TextColumn(description), TimeElapsedColumn())
    with Progress(*columns, console=console, transient=True) as spinner:
        spinner.add_task(description, total=None)
        yield
