"""``staticmap demo``: simulate a short drive and build its clean map with the default weights."""

from __future__ import annotations

from pathlib import Path

import typer

from staticmap.cli.app import app

# Seed 42 is none of the training (100-105) or evaluation (900, 901) seeds of the default weights.
DEMO_SEED = 42


@app.command()
def demo(
    out: Path = typer.Option(..., "--out", "-o", help="Output folder."),
    frames: int = typer.Option(60, "--frames", "-n", min=10, help="Scans to simulate (10 Hz)."),
    seed: int = typer.Option(DEMO_SEED, "--seed", "-s", help="Seed of the simulated town and traffic."),
) -> None:
    """Simulate a drive and build its clean static map with the default MambaMOS weights.

    Poses come from KISS-ICP and the pose graph, as for real data; the ghost table is printed
    at the end. A few minutes on 2 cores.

    Writes OUT/sequence (SemanticKITTI layout) and OUT/map (static_map.ply, raw_map.ply,
    report.json, report.png, ...).
    """
    from staticmap.build.config import BuildConfig
    from staticmap.build.pipeline import build_static_map
    from staticmap.build.report import format_table
    from staticmap.config import dump_config
    from staticmap.datasets import open_sequence, write_semantic_kitti
    from staticmap.output_folder import check_output
    from staticmap.simulation import SimulationConfig, simulate

    sequence_dir, map_dir = out / "sequence", out / "map"
    check_output(map_dir, overwrite=True)  # before any work: OUT must be writable (the build's own check)
    settings = SimulationConfig(frames=frames, seed=seed)
    if not (sequence_dir / "simulation.yaml").is_file():
        typer.echo(f"simulating {frames} scans (seed {seed}) into {sequence_dir}")
        write_semantic_kitti(sequence_dir, simulate(settings), overwrite=True,
                             extra_text={"simulation.yaml": dump_config(settings)})
    # A rerun of the demo replaces its own map.
    report = build_static_map(open_sequence(sequence_dir), BuildConfig(), map_dir, overwrite=True)
    typer.echo(format_table({"mambamos labeler": report}))
    typer.echo(f"wrote {map_dir}/static_map.ply, raw_map.ply, report.json, report.png")
