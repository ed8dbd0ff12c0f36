"""The ``staticmap`` command line. Each command lives in its own module."""

from __future__ import annotations

import sys

from staticmap.cli.app import app
# Command modules are imported below as they are added.
import staticmap.cli.info  # noqa: F401  (registers `staticmap info`)
from staticmap.errors import StaticMapError


def main() -> None:
    """Entry point: user-facing errors print one line, not a traceback."""
    try:
        app()
    except StaticMapError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
