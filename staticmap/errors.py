"""staticmap's errors. Bad input is ``DataError``, one class for both packages (defined in
``mambamos.errors``, the lower package); ``USER_ERRORS`` is what a command line prints as one
line instead of a traceback."""

from __future__ import annotations

import signal
import sys
from collections.abc import Callable

from mambamos.errors import DataError, MambaMOSError

__all__ = ["DataError", "StaticMapError", "USER_ERRORS", "run_command_line"]


class StaticMapError(Exception):
    """Base class of the errors staticmap raises on purpose (besides ``DataError``)."""


USER_ERRORS = (StaticMapError, MambaMOSError)


def run_command_line(app: Callable[[], None]) -> None:
    """Run a command line (both packages' ``main``): an error raised on purpose, an existing
    output or a system error (full disk, permissions) prints one line and exits with 2, never a
    traceback; SIGTERM (kill, a scheduler's time limit) unwinds as Ctrl-C does, so work folders
    are removed."""
    signal.signal(signal.SIGTERM, _terminated)
    try:
        app()
    except (*USER_ERRORS, FileExistsError) as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    except OSError as error:  # the system's words and the file
        where = f"{error.filename}: " if error.filename else ""
        print(f"error: {where}{error.strerror or error}", file=sys.stderr)
        sys.exit(2)


def _terminated(signum, frame) -> None:
    raise SystemExit(128 + signum)
