"""The per-voxel cap of the raw map: which points of a scan the map keeps.

A long drive puts thousands of points into the voxels near the road; the map keeps a few per
voxel, spread over it: at most one point per sub-cell (``cap_cells`` per axis, so 8 sub-cells
of 5 cm in a 0.1 m voxel at 2) and at most ``max_points_per_voxel`` in all, first come first
kept. Spread matters because the map is scored, and used, by the distance from any input point
to its nearest map point: 8 points of one scan line cover a voxel worse than 8 in different
sub-cells. Memory: one count and one bit mask per voxel, in pages (``PagedArray``): the pages
of voxels the drive has left go to the work folder.

``keep`` is one compiled pass over the scan's points in order (``_keep``), which keeps what the
former sort-based form (``keep_sorted``, kept as the tests' reference) keeps: a point is the
first of its sub-cell in the scan (a mask per distinct voxel of the scan says which sub-cells
it has seen), its sub-cell is not used yet, and its voxel holds fewer than ``cap`` points; the counts
and masks are updated in place (the unique, argsort and ``ufunc.at`` calls cost ~40 ms a
64-beam scan, a third of ``add_scan``).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.kernels import kernel
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.pages import PagedArray
from staticmap.integrator.unique import unique_inverse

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

    def keep(
        self,
        ids: np.ndarray,
        points: np.ndarray,
        voxels: int,
        numbered: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Which points (voxel ``ids``) the map keeps; counts them. ``voxels``: the index size;
        ``numbered``: (the scan's distinct ids, each point's position among them), where the
        caller has them (``AreaIndex.insert_numbered``)."""
        self.point_count.resize(voxels)
        self.used.resize(voxels)
        distinct, inverse = unique_inverse(ids) if numbered is None else numbered
        # Positions of the distinct ids in the resident buffers (pages brought in and marked
        # changed: a superset of the pages the kept points change); the buffers after both.
        count_at = self.point_count.positions(distinct, write=True)
        used_at = self.used.positions(distinct, write=True) if self.cells else count_at[:0]
        used = self.used.flat() if self.cells else np.zeros(0, np.uint8)
        return _keep(
            np.asarray(points),
            float(self.voxel_size),
            int(self.cells),
            int(self.cap),
            self.point_count.flat(),
            count_at,
            used,
            used_at,
            np.ascontiguousarray(inverse, np.int64),
        )

    def keep_sorted(self, ids: np.ndarray, points: np.ndarray, voxels: int) -> np.ndarray:
        """``keep`` by sorting (the former form: the tests' reference)."""
        self.point_count.resize(voxels)
        self.used.resize(voxels)
        kept = np.ones(len(ids), bool)
        if self.cells:
            cell = self._sub_cells(np.asarray(points))
            _, first = np.unique(ids * self.cells**3 + cell, return_index=True)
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
        rank = np.arange(len(order)) - np.repeat(
            group_start, np.diff(np.r_[group_start, len(order)])
        )
        fits = np.zeros(len(ids), bool)
        fits[order] = self.point_count.gather(sorted_ids) + rank < self.cap
        return fits


@kernel
def _keep(points, voxel_size, cells, cap, count, count_at, used, used_at, inverse):
    """``VoxelCap.keep`` over the points in order: point i's voxel is the scan's distinct
    voxel ``v = inverse[i]``, whose count and sub-cell mask are ``count[count_at[v]]`` and
    ``used[used_at[v]]`` (updated in place). The sub-cell as ``_sub_cells`` computes it."""
    n = inverse.shape[0]
    kept = np.zeros(n, np.bool_)
    seen = np.zeros(count_at.shape[0] if cells else 0, np.uint64)  # sub-cells this scan saw
    for i in range(n):
        v = inverse[i]
        bit = np.uint64(0)
        if cells:
            cell = 0
            for a in range(3):
                scaled = np.float64(points[i, a]) / voxel_size
                scaled = (scaled - np.floor(scaled)) * cells
                cell = cell * cells + min(np.int64(scaled), cells - 1)
            bit = np.uint64(1) << np.uint64(cell)
            if seen[v] & bit:  # not the first point of its sub-cell in this scan
                continue
            seen[v] |= bit
            if np.uint64(used[used_at[v]]) & bit:  # an earlier scan kept a point there
                continue
        if cap and count[count_at[v]] >= cap:
            continue
        kept[i] = True
        count[count_at[v]] += 1
        if cells:
            used[used_at[v]] |= bit
    return kept
