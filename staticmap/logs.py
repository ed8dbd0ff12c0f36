"""Logging set-up shared by both command lines (a ground-floor module, so that the
``mambamos`` CLI does not lean on the ``staticmap`` CLI)."""

from __future__ import annotations

import logging


def setup_logging(level: int = logging.INFO) -> None:
    """Rich log lines on stderr for the command lines (``staticmap`` and ``mambamos``)."""
    from rich.console import Console
    from rich.logging import RichHandler

    # Logs go to stderr so that stdout carries only the result (``info --json | jq`` works).
    logging.basicConfig(
        level=level,
        format="%(message)s",
        datefmt="[%X]",
        handlers=[RichHandler(console=Console(stderr=True), show_path=False,
                              rich_tracebacks=False)],
        force=True,
    )
