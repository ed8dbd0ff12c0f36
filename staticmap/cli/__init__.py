"""The ``staticmap`` command line. Each command lives in its own module."""

from __future__ import annotations

# Each import registers the commands of one module.
import staticmap.cli.adapt  # noqa: F401
import staticmap.cli.build  # noqa: F401
import staticmap.cli.demo  # noqa: F401
import staticmap.cli.info  # noqa: F401
import staticmap.cli.kernels  # noqa: F401
import staticmap.cli.many  # noqa: F401
import staticmap.cli.poses  # noqa: F401
import staticmap.cli.simulate  # noqa: F401
import staticmap.cli.stream  # noqa: F401
import staticmap.cli.view  # noqa: F401
from staticmap.cli.app import app
from staticmap.errors import run_command_line


def main() -> None:
    """Entry point: user-facing errors print one line, not a traceback."""
    run_command_line(app)
