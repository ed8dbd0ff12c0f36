"""``staticmap simulate --background SEQ``: moving objects ray-cast into a real sequence."""

from __future__ import annotations

import json
from pathlib import Path

import typer


def write_composite(
    out: Path,
    background: Path,
    poses_path: Path | None,
    frames: int,
    seed: int,
    movers: int,
    standing: int,
    kinds: str | None,
    ignore_beyond: float | None,
    overwrite: bool,
) -> None:
    """Compose ``background`` (its first ``frames`` scans) and write it in the SemanticKITTI layout."""
    from staticmap.datasets import open_sequence, write_semantic_kitti
    from staticmap.errors import DataError
    from staticmap.io.kitti import read_kitti_poses
    from staticmap.simulation.composite import CompositeConfig, CompositedSequence

    data = open_sequence(background)
    poses = None if poses_path is None else read_kitti_poses(poses_path)
    fields = {"seed": seed, "movers": movers, "standing": standing, "ignore_beyond": ignore_beyond}
    if kinds:
        fields["kinds"] = [kind.strip() for kind in kinds.split(",") if kind.strip()]
    try:
        config = CompositeConfig(**fields)
        sequence = CompositedSequence(data, poses, config)
    except ValueError as error:
        if isinstance(error, DataError):
            raise
        raise DataError(background, f"invalid composition: {error}") from None
    count = min(frames, len(sequence))
    record = {
        "background": str(background),
        "poses": None if poses_path is None else str(poses_path),
        "frames": count,
        **config.model_dump(),
    }
    write_semantic_kitti(
        out,
        (sequence[i] for i in range(count)),
        overwrite=overwrite,
        inputs=[background, poses_path],
        extra_text={"composite.json": json.dumps(record, indent=2) + "\n"},
    )
    typer.echo(f"wrote {count} composited scans of {background} to {out}")
