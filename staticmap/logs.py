"""Logging set-up shared by both command lines (a ground-floor module, so that the
``mambamos`` CLI does not lean on the ``staticmap`` CLI)."""

from __future__ import annotations

import logging

# Loggers whose INFO lines are the stages' inner workings (voxels seen through, areas scored,
# closures rejected): shown with ``-v`` only, so that a build's output is its result.
DETAIL_LOGGERS = (
    "staticmap.integrator",
    "staticmap.pipeline.scoring",
    "staticmap.poses.loops",
    "staticmap.poses.graph",
    "staticmap.crop.ego",
    "staticmap.crop.view",
    "staticmap.pipeline.ground",
    "staticmap.pipeline.derived",
)


def setup_logging(level: int = logging.INFO) -> None:
    """Rich log lines on stderr for the command lines (``staticmap`` and ``mambamos``)."""
    from rich.console import Console
    from rich.logging import RichHandler

    # Logs go to stderr so that stdout carries only the result (``info --json | jq`` works).
    logging.basicConfig(
        level=level,
        format="%(message)s",
        datefmt="[%X]",
        handlers=[
            RichHandler(console=Console(stderr=True), show_path=False, rich_tracebacks=False)
        ],
        force=True,
    )
    for name in DETAIL_LOGGERS:
        logging.getLogger(name).setLevel(
            logging.NOTSET if level <= logging.DEBUG else max(level, logging.WARNING)
        )


def verbose() -> bool:
    """Whether the command line was asked for details (``-v``: debug logging)."""
    return logging.getLogger().isEnabledFor(logging.DEBUG)
