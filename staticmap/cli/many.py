"""``staticmap build-many DRIVE... --out DIR``: one build per drive, on Ray or a process pool."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from staticmap.cli.app import app
from staticmap.cli.build import labeler_overrides

BUILD_MANY_HELP = (
    "Build many drives at once, each as [bold]staticmap build[/bold] does, into DIR/<drive "
    "name>/: one Ray task per drive (--ray ADDRESS: a cluster started by [bold]ray start "
    "--head[/bold]; without it a Ray instance on this machine, or a process pool when Ray is "
    "not installed). Drives already built in DIR are skipped (--overwrite rebuilds them); a "
    "drive that fails is reported and the others go on. Writes DIR/summary.json."
)


@app.command("build-many", help=BUILD_MANY_HELP)
def build_many_command(
    drives: List[Path] = typer.Argument(..., help="The drives (anything build reads)."),
    out: Path = typer.Option(..., "--out", "-o", help="The batch's folder: DIR/<drive name>/."),
    ray: Optional[str] = typer.Option(
        None, "--ray", help="auto (the cluster ray start began) or the head's IP:PORT."
    ),
    processes: bool = typer.Option(
        False, "--processes", help="A process pool on this machine, even with Ray installed."
    ),
    cpus_per_drive: float = typer.Option(
        2,
        "--cpus-per-drive",
        min=0.1,
        help="CPUs each drive's build holds (2: the build and its labeler process).",
    ),
    retries: int = typer.Option(2, "--retries", min=0, help="Retries of a worker that dies."),
    overwrite: bool = typer.Option(
        False, "--overwrite", help="Rebuild drives already built in DIR (only this tool's)."
    ),
    labeler: Optional[str] = typer.Option(None, help="mambamos (default), oracle or none."),
    weights: Optional[Path] = typer.Option(None, help="MambaMOS weights (default: shipped)."),
    mos_stride: Optional[int] = typer.Option(None, "--mos-stride", min=1),
    device: Optional[str] = typer.Option(None, help="MambaMOS's torch device (cpu, cuda, auto)."),
    config: Optional[Path] = typer.Option(None, "--config", "-c", help="YAML of BuildConfig."),
    frames: Optional[str] = typer.Option(None, help="Frame range A:B of every drive."),
    poses: Optional[str] = typer.Option(None, help="smoothed (default), odometry, ground-truth."),
    ego: Optional[str] = typer.Option(None, "--ego", help="auto (default), box or off."),
    topic: Optional[str] = typer.Option(
        None, "--topic", "-t", help="Point-cloud topic of ROS bags with several."
    ),
) -> None:
    from rich.console import Console

    from staticmap.config import load_config
    from staticmap.labelers.preflight import check_labeler
    from staticmap.pipeline.config import BuildConfig
    from staticmap.pipeline.many.batch import build_many
    from staticmap.pipeline.many.summary import summary_table

    overrides = {
        "labeler": labeler_overrides(labeler, weights, mos_stride, device),
        "poses": {"source": poses},
        "crop": {"ego": ego},
    }
    settings = load_config(BuildConfig, config, **overrides)
    check_labeler(settings.labeler)  # a wrong weights file fails now, not in every task
    summary = build_many(
        drives,
        out,
        settings,
        ray=ray,
        processes=processes,
        cpus_per_drive=cpus_per_drive,
        retries=retries,
        overwrite=overwrite,
        frames=frames,
        inputs=[config, weights],
        topic=topic,
    )
    Console(width=140).print(summary_table(summary))
    typer.echo(f"wrote {summary['summary_file']}")
    if summary["failed"]:
        raise typer.Exit(1)
