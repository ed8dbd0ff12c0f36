"""SA/DA of the build's map, as ``score_map`` counts them, without querying every point.

``score_map`` looks up every ground-truth point's nearest static map point. In the build the
ground truth is the scans' own points and the static map is made of those very points, so a
point the map kept static is 0 m from itself: kept, no query needed (about 95 % of them). Only
the rest (points judged moving, points over the voxel cap) are queried, against the static
points in their voxel neighbourhood: any point within the tolerance lies there. The counts are
exactly ``score_map``'s (``tests/test_build_scoring.py``).
"""

from __future__ import annotations

import math
from typing import Iterator

import numpy as np

from staticmap.integrator import VoxelMapIntegrator
from staticmap.integrator.keys import neighbour_offsets
from staticmap.integrator.map import MapResult
from staticmap.metrics import TOLERANCE, GhostScores, score_map


def score_build_map(integrator: VoxelMapIntegrator, result: MapResult, labelled: set[int],
                    tolerance: float = TOLERANCE, workers: int = 1) -> GhostScores:
    """The scores of ``score_map(static points, labelled scans' points)`` for this build."""
    counts = np.zeros(4, np.int64)  # N_s, N_d, static kept, dynamic removed
    rest_points, rest_voxels, rest_dynamic = [], [], []
    for index, in_static, scan in _scans_with_static_flags(integrator, result, labelled):
        dynamic = np.asarray(scan["moving_gt"], bool)
        counts += [(~dynamic).sum(), dynamic.sum(), (~dynamic & in_static).sum(), 0]
        rest = ~in_static
        rest_points.append(scan["points"][rest])
        rest_voxels.append(scan["voxel"][rest])
        rest_dynamic.append(dynamic[rest])
    if not rest_points:
        return GhostScores(*(int(c) for c in counts))
    voxels = np.concatenate(rest_voxels)
    near = _static_near(integrator, result, voxels, tolerance)
    queried = score_map(result.points[near], [(np.concatenate(rest_points),
                                               np.concatenate(rest_dynamic))],
                        tolerance=tolerance, workers=workers)
    # The queried points are all outside the static map: the static ones count as N_s only.
    counts += [0, 0, queried.static_kept, queried.dynamic_removed]
    return GhostScores(*(int(c) for c in counts))


def _scans_with_static_flags(integrator: VoxelMapIntegrator, result: MapResult,
                             labelled: set[int]) -> Iterator[tuple[int, np.ndarray, dict]]:
    """(scan index, which of its points are in the static map, its saved data) per labelled scan."""
    scan_of_row, point_of_row = integrator.store.column("scan"), integrator.store.column("point")
    static_rows = np.flatnonzero(result.static)
    order = np.argsort(scan_of_row[static_rows], kind="stable")  # rows of a scan together
    static_rows = static_rows[order]
    scans = scan_of_row[static_rows]
    for index, scan in integrator.scan_data():
        if index not in labelled:
            continue
        start, stop = np.searchsorted(scans, [index, index + 1])
        in_static = np.zeros(len(scan["points"]), bool)
        in_static[point_of_row[static_rows[start:stop]]] = True
        yield index, in_static, scan


def _static_near(integrator: VoxelMapIntegrator, result: MapResult, voxels: np.ndarray,
                 tolerance: float) -> np.ndarray:
    """Static rows of the map in the voxels within ``tolerance`` of the given voxel ids."""
    # |p - q| <= tolerance moves each voxel coordinate by at most ceil(tolerance / voxel).
    radius = max(1, math.ceil(tolerance / integrator.config.voxel_size))
    keys = integrator.index.keys_by_id()[np.unique(voxels)]
    around = (keys[:, None] + neighbour_offsets(radius)[None, :]).reshape(-1)
    ids = integrator.index.lookup(np.unique(around))
    marked = np.zeros(len(integrator.index), bool)
    marked[ids[ids >= 0]] = True
    return result.static & marked[integrator.store.column("voxel")]
