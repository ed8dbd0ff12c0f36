"""``staticmap simulate``: write a synthetic sequence with exact labels and poses."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer

from staticmap.cli.app import app


@app.command()
def simulate(
    out: Path = typer.Argument(
        ..., help="Output folder (SemanticKITTI layout: velodyne/, labels/, poses.txt)."
    ),
    frames: int = typer.Option(100, "--frames", "-n", min=1, help="Number of scans (10 Hz)."),
    seed: int = typer.Option(
        0, "--seed", "-s", help="Seed of the town, the traffic and the noise."
    ),
    beams: Optional[int] = typer.Option(
        None, help="LiDAR beams: 64 (HDL-64E), 32 (HDL-32E), 16, or any."
    ),
    model: Optional[str] = typer.Option(
        None, help="Sensor model: hdl-64e, hdl-32e, vlp-16, os1-64, os1-128 (sets the beams)."
    ),
    sweep: Optional[str] = typer.Option(
        None,
        help="snapshot (deskewed scans) or raw (motion-distorted sweeps with per-point times).",
    ),
    columns: Optional[int] = typer.Option(None, help="Azimuth steps per revolution."),
    max_range: Optional[float] = typer.Option(None, help="Maximum range in metres."),
    speed: Optional[float] = typer.Option(None, help="Ego cruise speed in m/s."),
    moving_cars: Optional[int] = typer.Option(None, help="Number of moving cars."),
    pedestrians: Optional[int] = typer.Option(None, help="Number of walking pedestrians."),
    cyclists: Optional[int] = typer.Option(None, help="Number of cyclists."),
    config: Optional[Path] = typer.Option(
        None, "--config", "-c", help="YAML with SimulationConfig fields."
    ),
    randomize: bool = typer.Option(
        False,
        help="Draw sensor, town, traffic and sensor effects from the seed "
        "(staticmap.simulation.randomized_config); the options above override the draw.",
    ),
    preview: bool = typer.Option(
        False, help="Also write preview.png, a top-down view of the sequence."
    ),
    overwrite: bool = typer.Option(
        False, help="Replace an earlier run in OUT (only a folder this tool wrote)."
    ),
    background: Optional[Path] = typer.Option(
        None,
        help="Composition: a real sequence to ray-cast moving objects into (every scan, up to "
        "--frames) instead of simulating a town; its poses.txt, or --background-poses.",
    ),
    background_poses: Optional[Path] = typer.Option(
        None, help="KITTI poses of --background (e.g. staticmap poses' poses.txt)."
    ),
    movers: int = typer.Option(8, min=0, help="Composition: moving objects inserted."),
    standing: int = typer.Option(
        4, min=0, help="Composition: standing objects, the same in every scan (static)."
    ),
    kinds: Optional[str] = typer.Option(
        None,
        help="Composition: object kinds, comma-separated "
        "(car, van, bus, trailer, person, cyclist, fence, generic; default all).",
    ),
    ignore_beyond: Optional[float] = typer.Option(
        None,
        help="Composition, background without labels: label its points beyond this range 0 (ignored).",
    ),
) -> None:
    """Simulate a closed-loop urban drive and write it in the SemanticKITTI layout.

    Example: [bold]staticmap simulate data/sim --frames 100 --seed 0[/bold]
    """
    from staticmap.output_folder import check_output

    # Before any work, and before open3d loads.
    check_output(out, overwrite, inputs=[config, background, background_poses])

    from mambamos.labels import is_moving
    from staticmap.config import dump_config, given_values, load_config
    from staticmap.datasets import write_semantic_kitti
    from staticmap.errors import DataError
    from staticmap.simulation import SimulationConfig, randomized_config
    from staticmap.simulation import simulate as make_sequence

    if background is not None:
        from staticmap.cli.composite import write_composite

        write_composite(
            out,
            background,
            background_poses,
            frames,
            seed,
            movers,
            standing,
            kinds,
            ignore_beyond,
            overwrite,
        )
        return

    overrides = {
        "frames": frames,
        "seed": seed,
        "speed": speed,
        "sensor": {
            "beams": beams,
            "model": model,
            "sweep": sweep,
            "columns": columns,
            "max_range": max_range,
        },
        "traffic": {"moving_cars": moving_cars, "pedestrians": pedestrians, "cyclists": cyclists},
    }
    if randomize and config is not None:
        raise typer.BadParameter("--randomize draws the whole config: give it without --config")
    if randomize:
        overrides = {
            k: v for k, v in given_values(overrides).items() if k not in ("frames", "seed")
        }
        try:
            settings = randomized_config(seed, frames, **overrides)
        except ValueError as error:  # pydantic's ValidationError is a ValueError
            raise DataError(None, f"invalid config: {error}") from None
    else:
        settings = load_config(SimulationConfig, config, **overrides)
    sequence = make_sequence(settings)
    preview_points: list = []
    step = max(1, frames // 60)

    def scans():
        # Keep a thinned copy of every step-th scan for the preview while writing.
        for scan in sequence:
            if preview and scan.index % step == 0:
                keep = slice(None, None, 2)
                preview_points.append((scan.world_points()[keep], is_moving(scan.labels)[keep]))
            yield scan

    write_semantic_kitti(
        out,
        scans(),
        overwrite=overwrite,
        inputs=[config],
        extra_text={"simulation.yaml": dump_config(settings)},
    )
    if preview:
        import numpy as np

        from staticmap.topdown import plot_topdown

        points = np.concatenate([p for p, _ in preview_points])
        moving = np.concatenate([m for _, m in preview_points])
        plot_topdown(
            points,
            moving,
            out / "preview.png",
            f"simulated sequence, seed {seed}",
            sequence.poses[:, :3, 3],
        )
    typer.echo(f"wrote {frames} scans to {out}")
