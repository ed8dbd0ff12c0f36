"""The Typer application; command modules register themselves on ``app``.

Heavy imports (open3d, torch, kiss_icp) happen inside the commands so that ``--help`` is instant.
"""

from __future__ import annotations

import logging

import typer

from staticmap.logs import setup_logging

app = typer.Typer(
    name="staticmap",
    help="Clean static maps from LiDAR sequences: odometry, pose-graph smoothing, "
    "moving-object segmentation (MambaMOS) and ghost-free map integration.",
    no_args_is_help=True,
    rich_markup_mode="rich",
    pretty_exceptions_enable=False,
)


def _version(value: bool) -> None:
    if value:
        from staticmap import __version__

        typer.echo(f"staticmap {__version__}")
        raise typer.Exit()


@app.callback()
def main_callback(
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Debug logging."),
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    setup_logging(logging.DEBUG if verbose else logging.INFO)
