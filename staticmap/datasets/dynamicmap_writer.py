"""Writer of the DynamicMap-benchmark layout: pcd/NNNNNN.pcd (world frame, pose in VIEWPOINT)
and gt_cloud.pcd (every frame concatenated, intensity 1 for moving points, 0 otherwise).

As the benchmark's KITTI extractor does, the per-frame ``intensity`` column is the 0/1 moving
label, not the LiDAR intensity. The moving classes are SemanticKITTI 251-259. The benchmark's
extra rules for real KITTI (ego points within 3 m forced dynamic, a 50 m range cut) are not
applied: they correct real-data artefacts that our inputs do not have.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Iterable

import numpy as np
from tqdm import tqdm

from mambamos.labels import is_moving
from staticmap.datasets.dynamicmap import GT_CLOUD, pose_to_viewpoint
from staticmap.datasets.writing import OptionalColumn, scan_name
from staticmap.io.pcd import write_pcd
from staticmap.output_folder import output_folder
from staticmap.scan import Scan

log = logging.getLogger(__name__)


def frame_columns(points: np.ndarray, moving: np.ndarray) -> dict[str, np.ndarray]:
    return {
        "x": points[:, 0],
        "y": points[:, 1],
        "z": points[:, 2],
        "intensity": moving.astype(np.float32),
    }


def write_dynamicmap(
    out_dir: str | Path, scans: Iterable[Scan], overwrite: bool = False, progress: bool = True
) -> Path:
    """Write posed ``scans`` in the DynamicMap layout and return the folder.

    Without labels the frames get intensity 0 and no gt_cloud.pcd is written.
    """
    with output_folder(out_dir, overwrite=overwrite) as partial:
        labelled = OptionalColumn("labels")
        world_parts, moving_parts = [], []
        for frame, scan in enumerate(
            tqdm(scans, desc="writing frames", unit="scan", disable=not progress)
        ):
            if scan.pose is None:
                raise ValueError(
                    f"frame {frame} has no pose; the DynamicMap layout needs one per frame"
                )
            labelled.add(frame, None if scan.labels is None else True)
            world = scan.world_points()
            moving = np.zeros(len(world), bool) if scan.labels is None else is_moving(scan.labels)
            write_pcd(
                partial / "pcd" / f"{scan_name(frame)}.pcd",
                frame_columns(world, moving),
                viewpoint=pose_to_viewpoint(scan.pose),
            )
            world_parts.append(world)
            moving_parts.append(moving)
        if labelled.present:
            world = np.concatenate(world_parts) if world_parts else np.zeros((0, 3), np.float32)
            write_pcd(partial / GT_CLOUD, frame_columns(world, np.concatenate(moving_parts)))
        else:
            log.warning("%s: scans have no labels, so no %s is written", out_dir, GT_CLOUD)
    return Path(out_dir)
