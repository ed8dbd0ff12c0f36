"""The per-voxel cap of the raw map: which points of a scan the map keeps.

A long drive puts thousands of points into the voxels near the road; the map keeps a few per
voxel, spread over it: at most one point per sub-cell (``cap_cells`` per axis, so 8 sub-cells
of 5 cm in a 0.1 m voxel at 2) and at most ``max_points_per_voxel`` in all, first come first
kept. Spread matters because the map is scored, and used, by the distance from any input point
to its nearest map point: 8 points of one scan line cover a voxel worse than 8 in different
sub-cells. Memory: one count and one bit mask per voxel, in pages (``PagedArray``): the pages
of voxels the drive has left go to the work folder.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.pages import PagedArray

_MASKS = {1: np.uint8, 2: np.uint8, 3: np.uint32, 4: np.uint64}  # cap_cells -> bits per voxel


class VoxelCap:
    def __init__(self, config: IntegratorConfig, folder: Path):
        self.cap = config.max_points_per_voxel
        self.cells = config.cap_cells
        self.voxel_size = config.voxel_size
        self.point_count = PagedArray(np.int32, folder, "cap_count")  # points kept per voxel
        self.used = PagedArray(_MASKS.get(self.cells, np.uint8), folder, "cap_used")  # sub-cells

    def advance(self) -> None:
        """A scan is done: the pages it and its predecessors left idle go to disk."""
        self.point_count.advance()
        self.used.advance()

    def keep(self, ids: np.ndarray, points: np.ndarray, voxels: int) -> np.ndarray:
        """Which points (voxel ``ids``) the map keeps; counts them. ``voxels``: the index size."""
        self.point_count.resize(voxels)
        self.used.resize(voxels)
        kept = np.ones(len(ids), bool)
        if self.cells:
            cell = self._sub_cells(np.asarray(points))
            _, first = np.unique(ids * self.cells ** 3 + cell, return_index=True)
            kept[:] = False
            kept[first] = True  # the first point of each sub-cell in this scan
            bit = np.left_shift(np.ones(len(ids), self.used.dtype), cell.astype(self.used.dtype))
            kept &= (self.used.gather(ids) & bit) == 0
        if self.cap:
            kept &= self._under_count(ids, kept)
        self.point_count.add_at(ids[kept], 1)
        if self.cells:
            self.used.or_at(ids[kept], bit[kept])
        return kept

    def _sub_cells(self, points: np.ndarray) -> np.ndarray:
        """Sub-cell of each point in its voxel (0 to cells**3 - 1), one axis at a time (a dense
        scan of millions of points: 1-D temporaries), floor as ``voxel_coordinates`` does."""
        cell = np.zeros(len(points), np.int64)
        for axis in range(3):
            scaled = points[:, axis].astype(np.float64) / self.voxel_size
            scaled -= np.floor(scaled)
            scaled *= self.cells
            cell *= self.cells
            cell += np.minimum(scaled.astype(np.int64), self.cells - 1)
        return cell

    def _under_count(self, ids: np.ndarray, candidate: np.ndarray) -> np.ndarray:
        """Candidates that fit under ``cap`` (first come, first kept)."""
        chosen = np.flatnonzero(candidate)
        order = chosen[np.argsort(ids[chosen], kind="stable")]
        sorted_ids = ids[order]
        group_start = np.r_[0, np.flatnonzero(np.diff(sorted_ids)) + 1]
        rank = np.arange(len(order)) - np.repeat(group_start,
                                                 np.diff(np.r_[group_start, len(order)]))
        fits = np.zeros(len(ids), bool)
        fits[order] = self.point_count.gather(sorted_ids) + rank < self.cap
        return fits
