"""Pseudo-labels of a whole drive from the map's own evidence, both forward and backward in time.

Every scan goes into a :class:`VoxelMapIntegrator` (no MOS evidence), then every scan's rays are
cast through the map of the whole drive, so a voxel is seen through by earlier and later scans
alike. Per point: moving (class 3) when its voxel is seen through by at least ``min_free_scans``
scans with a seen-free neighbourhood (the integrator's void test), static (class 1) when its voxel
is persistent by the guard's test and not seen through, else 0 (ignored by the loss). The
classes are MambaMOS's (``mambamos.data.mos_classes``).
"""

from __future__ import annotations

import logging
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mambamos.labels import MOS_IGNORED, MOS_MOVING, MOS_STATIC
from staticmap.adapt.config import PseudoLabelConfig
from staticmap.errors import DataError
from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator

logger = logging.getLogger(__name__)


@dataclass
class PseudoLabels:
    targets: list[np.ndarray]  # per scan (position in the sequence): (N,) int64 class per point
    counts: dict = field(default_factory=dict)  # moving / static / ignored points

    def count(self, frames=None) -> dict:
        """Moving / static / ignored points of these frames (default: all)."""
        chosen = range(len(self.targets)) if frames is None else frames
        values = np.concatenate([self.targets[k] for k in chosen]) if len(chosen) else np.zeros(0)
        return {
            "moving": int((values == MOS_MOVING).sum()),
            "static": int((values == MOS_STATIC).sum()),
            "ignored": int((values == MOS_IGNORED).sum()),
        }


def pseudo_labels(
    sequence,
    poses: np.ndarray,
    integrator: IntegratorConfig | None = None,
    config: PseudoLabelConfig | None = None,
    progress: bool = True,
    work_dir: str | Path | None = None,
) -> PseudoLabels:
    """Per-point pseudo-labels of every scan of ``sequence`` with sensor-to-world ``poses``."""
    config = config or PseudoLabelConfig()
    integrator = (integrator or IntegratorConfig()).model_copy(
        update={
            "use_mos": False,
            "use_free_space": True,
            "holdout_every": config.holdout_every,
            "min_free_scans": config.min_free_scans,
            "guard": (integrator or IntegratorConfig()).guard.model_copy(update={"enabled": True}),
        }
    )
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape != (len(sequence), 4, 4):
        raise DataError(
            getattr(sequence, "path", None),
            f"{len(poses)} poses for {len(sequence)} scans (pseudo-labels)",
        )
    if len(sequence) < 2:
        raise DataError(
            getattr(sequence, "path", None),
            "pseudo-labels need at least 2 scans (one scan sees nothing through)",
        )
    with tempfile.TemporaryDirectory(prefix="pseudo-", dir=work_dir) as work:
        voxel_map = VoxelMapIntegrator(integrator, work)
        for k in tqdm(
            range(len(sequence)), desc="pseudo-labels: map", unit="scan", disable=not progress
        ):
            scan = sequence[k]
            voxel_map.add_scan(
                k,
                scan.world_points(poses[k]),
                poses[k][:3, 3],
                np.zeros(len(scan.points), np.float32),
                timestamp=scan.timestamp,
            )
        with tqdm(
            total=len(sequence), desc="pseudo-labels: rays", unit="scan", disable=not progress
        ) as bar:
            voxel_map.integrate_free_space(bar)
        void = voxel_map.void  # whole, per voxel id (the integrator keeps them in pages)
        persistent = voxel_map.guarded & ~void  # decided by the free-space pass
        targets = [np.zeros(0, np.int64)] * len(sequence)
        for k, data in voxel_map.scan_data():
            voxel = data["voxel"]
            target = np.full(len(voxel), MOS_IGNORED, np.int64)
            target[persistent[voxel]] = MOS_STATIC
            target[void[voxel]] = MOS_MOVING
            targets[k] = target
    labels = PseudoLabels(targets)
    labels.counts = labels.count()
    logger.info(
        "pseudo-labels: %(moving)d moving, %(static)d static, %(ignored)d ignored points",
        labels.counts,
    )
    return labels
