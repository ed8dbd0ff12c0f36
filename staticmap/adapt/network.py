"""Self-adaptation's bridge into the network: load, fine-tune, score and save MambaMOS
weights (the labeler's bridge, ``staticmap.labelers.mambamos``, only labels). Every import of
``mambamos`` is inside a function, so staticmap's adaptation imports torch only when it runs."""

from __future__ import annotations


def load_network(weights):
    """MambaMOS weights (file or shipped name) as a model on the CPU."""
    from mambamos.checkpoint import load_model

    return load_model(weights)


def save_network(model, path, extra: dict | None = None) -> None:
    from mambamos.checkpoint import save_checkpoint

    save_checkpoint(model, path, extra=extra)


def fine_tune_network(model, sequence, poses, targets, frames, config, progress: bool = True):
    """Fine-tune ``model`` in place on the windows ending at ``frames`` with per-point
    ``targets`` (MOS classes, 0 ignored); ``config`` is a ``staticmap.adapt.AdaptConfig``."""
    from mambamos.training.adapt import FineTuneSettings, TargetWindows, fine_tune

    windows = TargetWindows(
        sequence,
        poses,
        targets,
        frames,
        model.config.num_scans,
        model.config.grid_size,
        config.max_voxels,
        seed=config.seed,
    )
    return fine_tune(
        model,
        windows,
        FineTuneSettings(
            steps=config.steps,
            max_seconds=config.max_seconds,
            lr=config.lr,
            max_voxels=config.max_voxels,
            seed=config.seed,
        ),
        progress,
    )


def score_network(model, sequence, poses, targets, frames) -> dict:
    """The model's agreement with per-point targets on ``frames`` (``mambamos.training.adapt.target_score``)."""
    from mambamos.training.adapt import target_score

    return target_score(model, sequence, poses, targets, frames)


def network_poses(sequence, given):
    """The poses the network's windows use: ``given`` or KISS-ICP's (``mambamos.frontend``)."""
    from mambamos.frontend import window_poses

    return window_poses(sequence, given)


def write_network_labels(weights, sequence, out, poses, overwrite: bool, inputs) -> None:
    """Predict every scan with ``weights`` and write the labels folder ``out`` atomically."""
    from mambamos.frontend import write_predictions_folder

    write_predictions_folder(weights, sequence, out, poses, overwrite, inputs)
