"""Exceptions with messages that name the file and the frame."""

from __future__ import annotations

from pathlib import Path


class StaticMapError(Exception):
    """Base class of every error staticmap raises on purpose."""


class DataError(StaticMapError, ValueError):
    """Input data that cannot be used: the message names the file, the frame and the problem."""

    def __init__(self, path: str | Path | None, problem: str, frame: int | None = None):
        self.path = None if path is None else Path(path)
        self.frame = frame
        self.problem = problem
        where = [] if path is None else [str(path)]
        if frame is not None:
            where.append(f"frame {frame}")
        super().__init__(f"{': '.join(where)}: {problem}" if where else problem)
