"""``staticmap adapt``: self-adaptation of the MambaMOS weights to a drive (``mambamos adapt``
is its alias)."""

from __future__ import annotations

from pathlib import Path

import typer

from staticmap.cli.app import app


@app.command()
def adapt(
    sequence: str = typer.Argument(
        ..., help="The drive to adapt to (any layout staticmap reads); no labels needed."
    ),
    out: str = typer.Option(
        ...,
        "--out",
        "-o",
        help="Adapted weights (.pt); the model card is written beside "
        "them (.md). Load them with --weights OUT.",
    ),
    init: str = typer.Option(
        "default", "--weights", "-w", help="Weights to start from (file or shipped name)."
    ),
    steps: int = typer.Option(
        None,
        help="Fine-tune steps (default 240: the 15-minute budget of a 100-scan "
        "64-beam drive on 2 cores); more take longer and may learn more.",
    ),
    seconds: float = typer.Option(
        None, help="Stop fine-tuning after this many seconds (default 540)."
    ),
    labels: str = typer.Option(
        None,
        "--labels",
        help="Then label the drive with the adapted weights: "
        "LABELS/predictions/*.label and LABELS/probabilities/*.npy.",
    ),
    config: str = typer.Option(
        None, "--config", "-c", help="YAML with an AdaptConfig (staticmap.adapt)."
    ),
    poses: str = typer.Option(
        None,
        "--poses",
        help="KITTI poses file (sensor to world, one row per scan); "
        "default: the sequence's poses, else KISS-ICP odometry.",
    ),
    topic: str = typer.Option(
        None, "--topic", "-t", help="PointCloud2 topic of a ROS bag (when it has several)."
    ),
) -> None:
    """Self-adaptation: the drive labels itself (what other scans see through is moving, what many
    viewpoints keep hitting is static) and the weights are fine-tuned on it, on the CPU.

    The adapted weights are kept only when a held-out part of the drive agrees better with its
    pseudo-labels; otherwise OUT holds the starting weights unchanged (the card says which).
    """
    from staticmap.adapt import AdaptConfig
    from staticmap.adapt.network import network_poses, write_network_labels
    from staticmap.adapt.run import adapt_sequence
    from staticmap.config import load_config
    from staticmap.datasets import open_sequence
    from staticmap.datasets.base import check_count
    from staticmap.integrator import IntegratorConfig
    from staticmap.io.kitti import read_kitti_poses

    settings = load_config(AdaptConfig, config, init=init, steps=steps, max_seconds=seconds)
    if labels:
        from staticmap.output_folder import check_output

        check_output(labels, False, inputs=[sequence, poses, config])
    data = open_sequence(sequence, topic=topic)
    given = (
        None
        if poses is None
        else check_count(Path(poses), read_kitti_poses(poses), len(data), "poses")
    )
    posed = network_poses(data, given)
    pose_source = "estimated" if given is None and data.poses is None else "ground-truth"
    integrator = IntegratorConfig().for_pose_source(pose_source)
    result = adapt_sequence(data, posed, posed, out, settings, integrator)
    kept = "adapted" if result.adopted else f"starting weights kept ({result.summary['reason']})"
    typer.echo(f"wrote {result.weights} ({kept}) and {result.card}")
    if labels:
        write_network_labels(result.weights, data, labels, posed, False, [sequence, poses])
        typer.echo(f"wrote {labels}")
