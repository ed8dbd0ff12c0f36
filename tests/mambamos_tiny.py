"""Tiny hand-made SemanticKITTI sequences and a tiny model config for the training tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.scan import Scan

TINY_MODEL = dict(
    enc_depths=(1, 1),
    enc_channels=(8, 16),
    dec_depths=(1,),
    dec_channels=(8,),
    d_state=4,
    mlp_ratio=2.0,
    num_scans=3,
    grid_size=0.5,
    drop_path=0.0,
)


def tiny_scans(frames: int = 5, seed: int = 0, points: int = 400) -> list[Scan]:
    """A car-sized box moving 1 m per frame past a ground patch and a parked box; the sensor
    drives 0.5 m per frame along x. Points are in the sensor frame with exact labels."""
    rng = np.random.default_rng(seed)
    scans = []
    for k in range(frames):
        pose = np.eye(4)
        pose[0, 3] = 0.5 * k
        ground = np.column_stack(
            [rng.uniform(-15, 15, points), rng.uniform(-15, 15, points), np.full(points, -1.7)]
        )
        moving = rng.uniform(-1, 1, (points // 4, 3)) * [2.0, 0.9, 0.7] + [5.0 + 1.0 * k, 4.0, -0.9]
        parked = rng.uniform(-1, 1, (points // 4, 3)) * [2.0, 0.9, 0.7] + [8.0, -5.0, -0.9]
        world = np.concatenate([ground, moving, parked])
        labels = np.concatenate(
            [np.full(points, 40), np.full(points // 4, 252), np.full(points // 4, 10)]
        )
        labels[:5] = 0  # a few unlabeled returns
        sensor = world - pose[:3, 3]
        scans.append(
            Scan(
                points=sensor.astype(np.float32),
                index=k,
                timestamp=0.1 * k,
                intensity=rng.uniform(0, 1, len(world)).astype(np.float32),
                labels=labels.astype(np.uint32),
                pose=pose,
            )
        )
    return scans


def write_tiny_sequence(folder: Path, frames: int = 5, seed: int = 0) -> Path:
    from staticmap.datasets import write_semantic_kitti

    return write_semantic_kitti(folder, tiny_scans(frames, seed), progress=False)
