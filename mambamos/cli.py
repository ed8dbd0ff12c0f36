"""The ``mambamos`` command line. Heavy imports (torch) happen inside the commands."""

from __future__ import annotations

import logging
import sys

import typer

app = typer.Typer(
    name="mambamos",
    help="MambaMOS moving-object segmentation in plain PyTorch (CPU, or CUDA kernels when present).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


@app.callback()
def main_callback(verbose: bool = typer.Option(False, "--verbose", "-v", help="Debug logging.")) -> None:
    from staticmap.cli.app import setup_logging

    setup_logging(logging.DEBUG if verbose else logging.INFO)


def main() -> None:
    from staticmap.errors import StaticMapError

    try:
        app()
    except StaticMapError as error:
        print(f"error: {error}", file=sys.stderr)
        sys.exit(2)
