"""The ``staticmap`` command line. Each command lives in its own module."""

from __future__ import annotations

import sys

from staticmap.cli.app import app
from staticmap.cli import simulate  # noqa: F401,E402  (registers the command)
from staticmap.errors import StaticMapError


def main() -> None:
    """Entry point: user-facing errors print one line, not a traceback."""
    try:
        app()
    except StaticMapError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
