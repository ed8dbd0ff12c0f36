"""Compare maps (e.g. raw and clean) by ground truth or by free-space conflicts.

With a labelled sequence every map is scored as the DynamicMap benchmark does; without labels,
the sequence's rays give a label-free ghost estimate: the points of a map that lie in voxels
other scans see through.
"""

from __future__ import annotations

import numpy as np

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.keys import voxel_keys
from staticmap.metrics import ground_truth_chunks, score_map


def compare_maps(maps: dict[str, np.ndarray], sequence=None, poses: np.ndarray | None = None,
                 config: IntegratorConfig | None = None, progress: bool = False) -> dict[str, dict]:
    """A report per map: points, and ghosts (by labels, by free space, or unknown)."""
    reports = {name: {"points": int(len(points))} for name, points in maps.items()}
    if sequence is None:
        return reports
    if sequence.has_labels:
        for name, points in maps.items():
            scores = score_map(points, ground_truth_chunks(sequence, poses))
            reports[name].update(ghost_source="ground-truth labels", **scores.as_dict())
        return reports
    conflicts = free_space_conflicts(maps, sequence, poses, config or IntegratorConfig(), progress)
    for name, count in conflicts.items():
        reports[name].update(ghosts=count, ghost_source="free-space conflicts (no labels)")
    return reports


def free_space_conflicts(maps: dict[str, np.ndarray], sequence, poses: np.ndarray,
                         config: IntegratorConfig, progress: bool = False) -> dict[str, int]:
    """Points of each map in voxels that the sequence's rays see free (DUFOMap's void)."""
    from tqdm import tqdm

    all_keys = {name: voxel_keys(points, config.voxel_size) for name, points in maps.items()}
    occupied = np.unique(np.concatenate(list(all_keys.values())))
    space = FreeSpace(occupied, config)
    for k in tqdm(range(len(sequence)), desc="free space", unit="scan", disable=not progress):
        world = sequence[k].world_points(poses[k])
        space.add_scan(poses[k][:3, 3], world, voxel_keys(world, config.voxel_size))
    void = space.void()
    return {name: int(void[np.searchsorted(occupied, keys)].sum())
            for name, keys in all_keys.items()}
