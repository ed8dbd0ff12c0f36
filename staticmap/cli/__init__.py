"""The ``staticmap`` command line. Each command lives in its own module."""

from __future__ import annotations

import signal
import sys

# Each import registers the commands of one module.
import staticmap.cli.build  # noqa: F401
import staticmap.cli.demo  # noqa: F401
import staticmap.cli.info  # noqa: F401
import staticmap.cli.kernels  # noqa: F401
import staticmap.cli.poses  # noqa: F401
import staticmap.cli.simulate  # noqa: F401
import staticmap.cli.view  # noqa: F401
from staticmap.cli.app import app
from staticmap.errors import StaticMapError


def main() -> None:
    """Entry point: user-facing errors print one line, not a traceback."""
    # SIGTERM (kill, a scheduler's time limit) unwinds like Ctrl-C: work folders are removed.
    signal.signal(signal.SIGTERM, _terminated)
    try:
        app()
    except (StaticMapError, FileExistsError) as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
    except OSError as error:  # full disk, permissions: the system's words and the file
        where = f"{error.filename}: " if error.filename else ""
        print(f"error: {where}{error.strerror or error}", file=sys.stderr)
        sys.exit(2)


def _terminated(signum, frame) -> None:
    raise SystemExit(128 + signum)
