"""The static map's points of one area grouped by voxel id, and the 8-voxel look-up.

When the tolerance is at most half a voxel, every map point within it of a query lies in the
query's voxel or in the next one along each axis on the side of the voxel the query lies in:
8 voxels hold every candidate, and the distances are a k-d tree's (float64, the same sums).
"""

from __future__ import annotations

import itertools
import threading

import numpy as np

from staticmap.integrator.keys import pack_axes


class StaticBuckets:
    """Static map points in voxel-id order, with each voxel's range (CSR), and the look-up of
    the points within the tolerance of queries (the map's ``index`` finds the voxels)."""

    def __init__(
        self,
        index,
        voxel_size: float,
        points: np.ndarray,
        voxel: np.ndarray,
        lock: threading.Lock | None = None,
    ):
        self.index, self.voxel_size = index, voxel_size
        self.lock = lock or threading.Lock()  # the index reads areas back: one look-up at a time
        order = np.argsort(voxel, kind="stable")
        self.points = np.asarray(points, np.float32)[order]
        self.voxels, starts = np.unique(np.asarray(voxel)[order], return_index=True)
        self.offsets = np.r_[starts, len(order)].astype(np.int64)

    def _slots(self, keys: np.ndarray) -> np.ndarray:
        """Per key: its voxel's slot among the buckets; -1 where no static point lies in it."""
        with self.lock:
            ids = self.index.lookup(keys)
        slot = np.minimum(np.searchsorted(self.voxels, ids), len(self.voxels) - 1)
        return np.where((ids >= 0) & (self.voxels[slot] == ids), slot, -1)

    def near(self, queries: np.ndarray, tolerance: float) -> np.ndarray:
        """Per query point: a static map point lies within ``tolerance`` (<= half a voxel)."""
        queries = np.asarray(queries, np.float64)
        found = np.zeros(len(queries), bool)
        if not len(self.voxels):
            return found
        scaled = queries / self.voxel_size
        voxel = np.floor(scaled).astype(np.int64)
        side = np.where(scaled - voxel < 0.5, -1, 1)  # the neighbour voxel the tolerance reaches
        for steps in itertools.product((0, 1), repeat=3):
            pending = np.flatnonzero(~found)  # most queries are found in their own voxel
            shifted = [voxel[pending, a] + steps[a] * side[pending, a] for a in range(3)]
            slots = self._slots(pack_axes(*shifted))
            inside = pending[slots >= 0]
            slots = slots[slots >= 0]
            start = self.offsets[slots]
            size = self.offsets[slots + 1] - start
            query = np.repeat(inside, size)
            first = np.repeat(np.cumsum(size) - size, size)
            rows = np.repeat(start, size) + np.arange(len(query)) - first
            delta = self.points[rows].astype(np.float64) - queries[query]
            distance = np.sqrt(delta[:, 0] ** 2 + delta[:, 1] ** 2 + delta[:, 2] ** 2)
            found[query[distance <= tolerance]] = True
        return found
