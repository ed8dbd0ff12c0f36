"""Compare maps (e.g. raw and clean) by ground truth or by free-space conflicts.

With a labelled sequence every map is scored as the DynamicMap benchmark does; without labels,
the sequence's rays give a label-free ghost estimate: the points of a map that lie in voxels
scans see through. For a map that ``staticmap build`` cleaned, only the scans it held out of
the removal (``held_out_every``) count, so the estimate does not reuse the removal's evidence;
with ``held_out_every`` 0 every scan counts (circular for a map cleaned by the same rays).
"""

from __future__ import annotations

import numpy as np

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.keys import voxel_keys
from staticmap.metrics import ground_truth_chunks, score_maps


def held_out_positions(count: int, every: int) -> list[int]:
    """Positions of the scans a build holds out of the removal (every n-th; none for 0)."""
    return [k for k in range(count) if every > 0 and k % every == every - 1]


def compare_maps(
    maps: dict[str, np.ndarray],
    sequence=None,
    poses: np.ndarray | None = None,
    config: IntegratorConfig | None = None,
    progress: bool = False,
    held_out_every: int = 0,
) -> dict[str, dict]:
    """A report per map: points, and ghosts (by labels, by free space, or unknown). With labels
    and a map named "raw", every map is scored on the labelled points the raw map holds."""
    reports = {name: {"points": int(len(points))} for name, points in maps.items()}
    if sequence is None:
        return reports
    if sequence.has_labels:
        # Scored on the labelled points the raw map holds (``score_maps``), in one pass.
        reference = "raw" if "raw" in maps else None
        scores = score_maps(maps, ground_truth_chunks(sequence, poses), reference)
        for name, score in scores.items():
            reports[name].update(ghost_source="ground-truth labels", **score.as_dict())
        return reports
    scans = held_out_positions(len(sequence), held_out_every) if held_out_every else None
    if held_out_every and not scans:
        return reports  # too few scans to hold one out: no estimate
    conflicts = free_space_conflicts(
        maps, sequence, poses, config or IntegratorConfig(), progress, scans
    )
    source = (
        f"held-out scans' rays (every {held_out_every}th, {len(scans)} scans; no labels)"
        if scans
        else "free-space conflicts, all scans' rays (no labels)"
    )
    for name, count in conflicts.items():
        reports[name].update(ghosts=count, ghost_source=source)
    return reports


def free_space_conflicts(
    maps: dict[str, np.ndarray],
    sequence,
    poses: np.ndarray,
    config: IntegratorConfig,
    progress: bool = False,
    scans: list[int] | None = None,
) -> dict[str, int]:
    """Points of each map in voxels that the rays of ``scans`` (default: every scan of the
    sequence) see free (DUFOMap's void)."""
    from tqdm import tqdm

    all_keys = {name: voxel_keys(points, config.voxel_size) for name, points in maps.items()}
    occupied = np.unique(np.concatenate(list(all_keys.values())))
    space = FreeSpace(occupied, config)
    scans = range(len(sequence)) if scans is None else scans
    for k in tqdm(scans, desc="free space", unit="scan", disable=not progress):
        world = sequence[k].world_points(poses[k])
        space.add_scan(poses[k][:3, 3], world, voxel_keys(world, config.voxel_size))
    void = space.void()
    return {
        name: int(void[np.searchsorted(occupied, keys)].sum()) for name, keys in all_keys.items()
    }
