"""``staticmap demo``: simulate a short drive and build its clean map with the default weights."""

from __future__ import annotations

from pathlib import Path

import typer

from staticmap.cli.app import app

# Seed 42 is none of the training (100-105) or evaluation (900, 901) seeds of the default weights.
DEMO_SEED = 42
DEMO_OUT = Path("staticmap_demo")

HELP = (
    "Simulate a 60-scan drive through a town with traffic and build its clean static map with "
    "the shipped MambaMOS weights: KISS-ICP poses, the pose graph, MambaMOS, the voxel map, as "
    "for real data, then the ghost figures by the simulation's labels.\n\n"
    "About a minute on 2 idle cores (longer on a busy machine); about 140 MB. Writes "
    "OUT/sequence (the scans, SemanticKITTI layout) and OUT/map (static_map.ply, raw_map.ply, "
    "report.png, report.json); look at it with [bold]staticmap view OUT/map[/bold]."
)


@app.command(help=HELP)
def demo(
    out: Path = typer.Option(
        DEMO_OUT, "--out", "-o", help="Output folder (refused when not empty, unless --overwrite)."
    ),
    overwrite: bool = typer.Option(
        False,
        "--overwrite",
        help="Replace an earlier demo in OUT "
        "(its scans are reused when --frames and --seed match).",
    ),
    frames: int = typer.Option(60, "--frames", "-n", min=10, help="Scans to simulate (10 Hz)."),
    seed: int = typer.Option(
        DEMO_SEED, "--seed", "-s", help="Seed of the simulated town and traffic."
    ),
) -> None:
    from staticmap.cli.build import echo_summary
    from staticmap.config import dump_config
    from staticmap.datasets import open_sequence, write_semantic_kitti
    from staticmap.output_folder import check_output
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig
    from staticmap.simulation import SimulationConfig, simulate

    out = check_output(out, overwrite)  # before any work, as for build
    check_earlier_demo(out)
    sequence_dir, map_dir = out / "sequence", out / "map"
    settings = SimulationConfig(frames=frames, seed=seed)
    wanted = dump_config(settings)
    if _simulated_with(sequence_dir) == wanted:
        typer.echo(f"reusing the {frames} simulated scans in {sequence_dir}")
    else:
        typer.echo(f"simulating {frames} scans (seed {seed}) into {sequence_dir}")
        write_semantic_kitti(
            sequence_dir, simulate(settings), overwrite=True, extra_text={"simulation.yaml": wanted}
        )
        _mark(out, "scans")  # a demo folder from now on: --overwrite may replace it
    report = build_static_map(open_sequence(sequence_dir), BuildConfig(), map_dir, overwrite=True)
    _mark(out, report["run_id"])
    echo_summary(report, map_dir)


def check_earlier_demo(out: Path) -> None:
    """DataError when ``out`` holds an earlier run of another command (its marker says so):
    the demo would add its folders beside that run's files."""
    from staticmap.errors import DataError
    from staticmap.output_policy import read_marker

    marker = read_marker(out) if out.is_dir() else None
    if marker is not None and marker.get("command") != "demo":
        raise DataError(
            out, f"holds a staticmap {marker.get('command')} run, not a demo: choose another --out"
        )


def _simulated_with(sequence_dir: Path) -> str | None:
    """The simulation.yaml of the scans already in ``sequence_dir`` (None without)."""
    settings = sequence_dir / "simulation.yaml"
    return settings.read_text(encoding="utf-8") if settings.is_file() else None


def _mark(out: Path, run_id: str) -> None:
    from staticmap.output_policy import write_marker

    write_marker(out, "demo", run_id)
