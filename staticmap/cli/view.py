"""``staticmap view OUT``: look at a build's map (open3d's window, or a picture with --save)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from staticmap.cli.app import app

VIEW_HELP = (
    "Look at a build's map: the static map with the removed points in red and the sensor path "
    "in blue, in open3d's viewer (keys 1 raw map, 2 static map, 3 removed points, P path).\n\n"
    "Without a display, [bold]--save view.png[/bold] draws the same scene from above into a "
    "picture. OUT is a build's --out folder (or the demo's)."
)


@app.command(help=VIEW_HELP)
def view(
    out: Path = typer.Argument(..., help="The --out folder of a build (or of the demo)."),
    save: Optional[Path] = typer.Option(
        None, "--save", help="Write a PNG instead of opening a window (no display needed)."
    ),
    show: str = typer.Option(
        "raw", "--show", help="What --save draws: raw (kept and removed), static or removed."
    ),
) -> None:
    from staticmap.errors import DataError
    from staticmap.viewer import find_build, load_map_view

    if show not in ("raw", "static", "removed"):
        raise DataError(None, f"--show {show!r}: expected raw, static or removed")
    folder = find_build(out)
    if save is not None and save.suffix.lower() != ".png":
        raise DataError(save, "--save writes a PNG: give a name ending in .png")
    if save is None:
        from staticmap.viewer_window import check_display

        check_display()  # before reading the maps
    scene = load_map_view(folder)
    if save is not None:
        from staticmap.viewer_picture import save_view

        typer.echo(f"wrote {save_view(scene, save, show)}")
        return
    from staticmap.viewer_window import show_window

    show_window(scene, f"staticmap: {folder}")
