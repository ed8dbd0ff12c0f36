"""Errors raised on purpose, with messages that name the file and the frame.

They live in the network's package, the lower of the two: staticmap raises the same
``DataError`` (``staticmap.errors`` re-exports it), so a caller catches one class for bad input
whichever package found it."""

from __future__ import annotations

from pathlib import Path


class MambaMOSError(Exception):
    """Base class of every error the network's package raises on purpose."""


class DataError(MambaMOSError, ValueError):
    """Input data that cannot be used: the message names the file, the frame and the problem."""

    def __init__(self, path: str | Path | None, problem: str, frame: int | None = None):
        self.path = None if path is None else Path(path)
        self.frame = frame
        self.problem = problem
        where = [] if path is None else [str(path)]
        if frame is not None:
            where.append(f"frame {frame}")
        super().__init__(f"{': '.join(where)}: {problem}" if where else problem)
