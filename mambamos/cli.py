"""The ``mambamos`` command line. Heavy imports (torch) happen inside the commands."""

from __future__ import annotations

import logging
from pathlib import Path

import typer

from mambamos.weights import DEFAULT_WEIGHTS

app = typer.Typer(
    name="mambamos",
    help="MambaMOS moving-object segmentation in plain PyTorch (CPU, or CUDA kernels when present).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
)


@app.callback()
def main_callback(
    verbose: bool = typer.Option(False, "--verbose", "-v", help="Debug logging."),
) -> None:
    from staticmap.logs import setup_logging

    setup_logging(logging.DEBUG if verbose else logging.INFO)


def main() -> None:
    """Entry point: user-facing errors print one line, not a traceback."""
    from staticmap.errors import run_command_line

    run_command_line(app)


@app.command()
def summary(
    preset_name: str = typer.Option("paper", "--preset", help="Model preset: paper or cpu."),
) -> None:
    """Print the layer table and the parameter count of a preset."""
    from mambamos.model import MambaMOS
    from mambamos.presets import PRESETS, preset
    from mambamos.summary import summary_text

    if preset_name not in PRESETS:
        raise typer.BadParameter(f"unknown preset {preset_name!r}; choose one of {sorted(PRESETS)}")
    typer.echo(
        summary_text(MambaMOS(preset(preset_name)), title=f"MambaMOS preset '{preset_name}'")
    )


@app.command()
def convert(
    official: str = typer.Argument(..., help="Official model_best.pth (Pointcept wrapping)."),
    out: str = typer.Argument(..., help="Where to write the converted checkpoint."),
) -> None:
    """Convert an official MambaMOS checkpoint to this package's format (CPU-loadable)."""
    from mambamos.checkpoint import convert_official
    from mambamos.summary import count_parameters

    model = convert_official(official, out)
    typer.echo(f"wrote {out}: {count_parameters(model):,} parameters")


@app.command()
def train(
    data: list[str] = typer.Option(
        ..., "--data", "-d", help="SemanticKITTI-layout sequence folder (repeat for more)."
    ),
    preset_name: str = typer.Option("cpu", "--preset", help="Model preset: cpu or paper."),
    out: str = typer.Option(
        ..., "--out", "-o", help="Run folder: last.pt, log.jsonl, settings.json."
    ),
    epochs: float = typer.Option(
        50.0, help="Epochs (may be fractional); the OneCycle schedule spans them."
    ),
    batch_size: int = typer.Option(1, help="Windows per step and process."),
    lr: float = typer.Option(
        None, help="Base learning rate (default: 8e-5 x global batch for paper, 2e-3 for cpu)."
    ),
    max_voxels: int = typer.Option(
        None, help="Sphere-crop every window to at most this many voxels."
    ),
    max_steps: int = typer.Option(
        None, help="Stop after this many steps (checkpoint kept, resumable)."
    ),
    threads: int = typer.Option(None, help="torch CPU threads per process."),
    cache_scans: bool = typer.Option(False, help="Keep every scan read in memory."),
    resume: bool = typer.Option(True, help="Resume from OUT/last.pt when it exists."),
    init: str = typer.Option(
        None, help="Start from these weights (file or shipped name), fresh schedule."
    ),
    motion_augment: bool = typer.Option(
        False,
        help="Window transforms that remove appearance shortcuts (frozen/single windows, object "
        "freeze, motion injection, porous and occluded regions, pose noise, sweep distortion); the "
        "default weights' recipe (docs/model_card.md).",
    ),
    ray: str = typer.Option(
        None,
        "--ray",
        help="Train on Ray workers: auto (the cluster ray start began), the head's IP:PORT, or "
        "local (a Ray instance on this machine); see --workers.",
    ),
    workers: int = typer.Option(
        2,
        "--workers",
        min=1,
        help="Ray workers (DDP ranks) with --ray: gloo on CPUs, NCCL on GPUs.",
    ),
) -> None:
    """Train MambaMOS (single process, every rank under torchrun, or N Ray workers with --ray).

    Example: [bold]mambamos train --data data/sim/train_100 --data data/sim/train_101 --preset cpu --out runs/sim[/bold]
    """
    paths = [part for item in data for part in item.split(",") if part]
    _check_run_folder(out, [*paths, init])  # before torch loads

    from mambamos.presets import PRESETS
    from mambamos.training.train import TrainSettings
    from mambamos.training.train import train as run_training

    if preset_name not in PRESETS:
        raise typer.BadParameter(f"unknown preset {preset_name!r}; choose one of {sorted(PRESETS)}")
    settings = TrainSettings(
        data=paths,
        out=out,
        preset=preset_name,
        epochs=epochs,
        batch_size=batch_size,
        lr=lr,
        max_voxels=max_voxels,
        max_steps=max_steps,
        threads=threads,
        cache_scans=cache_scans,
        resume=resume,
        init=init,
        window_augment={} if motion_augment else None,
    )
    if ray is not None:
        from mambamos.training.on_ray import train_on_ray

        last = train_on_ray(settings, None if ray == "local" else ray, workers)
    else:
        last = run_training(settings)
    typer.echo(f"checkpoint: {last}")


@app.command("eval")
def evaluate(
    weights: str = typer.Option(
        DEFAULT_WEIGHTS, "--weights", "-w", help="Checkpoint file or shipped name (default)."
    ),
    data: list[str] = typer.Option(
        ..., "--data", "-d", help="Labelled sequence folder (repeat for more)."
    ),
    as_json: bool = typer.Option(False, "--json", help="Print the scores as JSON."),
    max_frames: int = typer.Option(None, help="Score only the first N frames of each sequence."),
    threads: int = typer.Option(
        1, help="torch CPU threads (more were 10-20x slower on a busy 2-core machine)."
    ),
    gate: bool = typer.Option(
        True, "--gate/--no-gate", help="Score after the visibility gate, as predict writes."
    ),
) -> None:
    """Moving IoU (official protocol, current scans) and the IoU/recall/precision by distance."""
    import json

    from mambamos.checkpoint import load_model

    _set_threads(threads)
    from mambamos.frontend import evaluate_sequence
    from mambamos.inference.evaluate import format_result
    from staticmap.datasets import open_sequence

    model = load_model(weights)
    results = {}
    for path in data:
        results[path] = evaluate_sequence(
            model, open_sequence(path), progress=not as_json, max_frames=max_frames, gate=gate
        )
    if as_json:
        typer.echo(
            json.dumps({"weights": weights, "sequences": results}, indent=2, allow_nan=False)
        )
        return
    for path, result in results.items():
        typer.echo(format_result(result, title=f"{path} (weights {weights})"))


@app.command()
def predict(
    sequence: str = typer.Argument(
        ..., help="Sequence folder, bag or capture (any layout staticmap reads)."
    ),
    out: str = typer.Option(
        ..., "--out", "-o", help="Writes OUT/predictions/*.label and OUT/probabilities/*.npy."
    ),
    weights: str = typer.Option(
        DEFAULT_WEIGHTS, "--weights", "-w", help="Checkpoint file or shipped name (default)."
    ),
    threads: int = typer.Option(
        1, help="torch CPU threads (more were 10-20x slower on a busy 2-core machine)."
    ),
    poses: str = typer.Option(
        None,
        "--poses",
        help="KITTI poses file (sensor to world, one row per scan); "
        "default: the sequence's poses, else estimated with KISS-ICP as staticmap build does.",
    ),
    topic: str = typer.Option(
        None, "--topic", "-t", help="PointCloud2 topic of a ROS bag (when it has several)."
    ),
    ego: str = typer.Option(
        "auto",
        "--ego",
        help="The sensor-frame crop before the network, as staticmap build's: returns within "
        "1 m and the ego vehicle's own, auto (the roof box and the returns that stay in place in "
        "the sensor frame), box or off (only the 1 m). Cropped points get label 0.",
    ),
    crop: bool = typer.Option(
        True, "--crop/--no-crop", help="--no-crop: the network reads every return, its car's too."
    ),
    gate: bool = typer.Option(
        True,
        "--gate/--no-gate",
        help="The visibility gate after the network: a cluster of flagged points stays moving "
        "only where the window's other scans saw its place free or its old place is now seen "
        "through (--no-gate: the network's own flags).",
    ),
    overwrite: bool = typer.Option(False, help="Replace OUT when it holds an earlier run."),
) -> None:
    """Per-scan moving predictions: .label files (9 static, 251 moving) and moving probabilities."""
    from mambamos.frontend import EGO_MODES, sensor_cropped, write_predictions_folder
    from mambamos.weights import check_weights
    from staticmap.datasets import open_sequence
    from staticmap.datasets.base import check_count
    from staticmap.io.kitti import read_kitti_poses
    from staticmap.output_folder import check_output

    if ego not in EGO_MODES:
        raise typer.BadParameter(f"one of {', '.join(EGO_MODES)}, not {ego!r}", param_hint="--ego")
    inputs = [sequence, poses, check_weights(weights)]  # the weights checked before any work
    check_output(out, overwrite, inputs=inputs)
    _set_threads(threads)
    data = sensor_cropped(open_sequence(sequence, topic=topic), ego if crop else None)
    given = (
        None
        if poses is None
        else check_count(Path(poses), read_kitti_poses(poses), len(data), "poses")
    )
    write_predictions_folder(weights, data, out, given, overwrite, inputs, gate)
    typer.echo(f"wrote {out}")


def _check_run_folder(out: str, inputs: list) -> None:
    from staticmap.output_policy import check_run_folder

    check_run_folder(out, inputs, ("last.pt", "settings.json", "log.jsonl"))


@app.command(
    context_settings={"allow_extra_args": True, "ignore_unknown_options": True},
    add_help_option=False,
)
def adapt(ctx: typer.Context) -> None:
    """Alias of [bold]staticmap adapt[/bold] (self-adaptation is the mapping tool's: it labels a
    drive by its own free space); every option is that command's."""
    from staticmap.cli import app as staticmap_app

    staticmap_app(["adapt", *ctx.args], prog_name="mambamos")


def _set_threads(threads: int | None) -> None:
    if threads:
        import torch

        torch.set_num_threads(threads)


if __name__ == "__main__":  # python -m mambamos.cli (torchrun -m mambamos.cli train ...)
    main()
