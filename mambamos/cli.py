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


@app.command()
def summary(preset_name: str = typer.Option("paper", "--preset", help="Model preset: paper or cpu.")) -> None:
    """Print the layer table and the parameter count of a preset."""
    from mambamos.model import MambaMOS
    from mambamos.presets import PRESETS, preset
    from mambamos.summary import summary_text

    if preset_name not in PRESETS:
        raise typer.BadParameter(f"unknown preset {preset_name!r}; choose one of {sorted(PRESETS)}")
    typer.echo(summary_text(MambaMOS(preset(preset_name)), title=f"MambaMOS preset '{preset_name}'"))


@app.command()
def convert(official: str = typer.Argument(..., help="Official model_best.pth (Pointcept wrapping)."),
            out: str = typer.Argument(..., help="Where to write the converted checkpoint.")) -> None:
    """Convert an official MambaMOS checkpoint to this package's format (CPU-loadable)."""
    from mambamos.checkpoint import convert_official
    from mambamos.summary import count_parameters

    model = convert_official(official, out)
    typer.echo(f"wrote {out}: {count_parameters(model):,} parameters")
