"""``staticmap poses SEQ --out DIR``: odometry, loop closures and a smoothed trajectory."""

from __future__ import annotations

from enum import Enum
from pathlib import Path
from typing import Optional

import typer

from staticmap.cli.app import app


class LoopSources(str, Enum):
    map_closures = "map_closures"
    proximity = "proximity"
    both = "both"


@app.command()
def poses(
    sequence: Path = typer.Argument(
        ..., help="A LiDAR sequence (SemanticKITTI layout, scan folder, ...)."
    ),
    out: Path = typer.Option(..., "--out", "-o", help="Output folder."),
    no_loops: bool = typer.Option(False, "--no-loops", help="Odometry only: no loop closures."),
    loops: Optional[LoopSources] = typer.Option(
        None,
        "--loops",
        case_sensitive=False,
        help="Loop candidate sources: map_closures (place recognition), proximity (the odometry "
        "prior) or both [default: both, or the config file's loops.sources].",
    ),
    config: Optional[Path] = typer.Option(
        None, "--config", "-c", help="YAML with PosesConfig sections."
    ),
    sequence_id: Optional[str] = typer.Option(
        None, "--sequence", "-s", help="Sequence id under a dataset root."
    ),
    overwrite: bool = typer.Option(
        False, help="Replace an earlier run in OUT (only a folder this tool wrote)."
    ),
    topic: Optional[str] = typer.Option(
        None, "--topic", "-t", help="PointCloud2 topic of a ROS bag (when it has several)."
    ),
) -> None:
    """Estimate the trajectory: KISS-ICP odometry, loop closures, GTSAM smoothing.

    Writes odometry_poses.txt and poses.txt (KITTI), poses_tum.txt, trajectory.json (closures, and ATE/RPE before and after smoothing where the sequence has ground-truth poses) and trajectory.png.

    Example: [bold]staticmap poses data/sim --out runs/sim[/bold]
    """
    from staticmap import open_sequence
    from staticmap.config import load_config, write_config
    from staticmap.output_folder import check_output, output_folder
    from staticmap.poses.output import write_outputs
    from staticmap.poses.pipeline import PosesConfig, estimate_poses

    inputs = [sequence, config]
    check_output(out, overwrite, inputs=inputs)  # before the odometry, not after it
    settings = load_config(
        PosesConfig,
        config,
        detect_loops=False if no_loops else None,
        loops={"sources": loops.value} if loops else None,
    )
    data = open_sequence(sequence, sequence=sequence_id, topic=topic)
    # The lock is held from before the odometry: a build into OUT meanwhile is refused.
    with output_folder(out, overwrite=overwrite, inputs=inputs, command="poses") as folder:
        result = estimate_poses(data, settings)
        summary = write_outputs(result, folder, data.poses, sequence)
        write_config(result.config, folder / "config.yaml")
    line = f"{summary['scans']} scans, {len(summary['closures'])} loop closures"
    if summary["candidate_sources"]:
        line += (
            " ("
            + ", ".join(
                f"{name} {count['candidates']} candidates/{count['used']} used"
                for name, count in summary["candidate_sources"].items()
            )
            + ")"
        )
    if summary["error"]:
        before, after = summary["error"]["odometry"], summary["error"]["smoothed"]
        line += f", ATE {before['ate_rmse']:.3f} m -> {after['ate_rmse']:.3f} m"
    typer.echo(f"{line}; wrote {out}")
