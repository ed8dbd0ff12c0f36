"""The persistence guard: a voxel the map keeps seeing in place is static, whatever MOS says.

A moving object cannot hold the same place while the sensor drives past and sees it from many
viewpoints; static structure does. Per cell (``cell_size`` by ``cell_height``, coarser than the
map's voxels so that sparse beams at range still hit it in most scans) the guard keeps how many
scans hit it, and the time, sensor odometer and sensor origin at its first and last hit. A voxel
is persistent when its cell was hit by at least ``min_hit_scans`` scans over ``min_span``
seconds, ``min_travel`` metres of sensor travel and ``min_viewpoint_change`` degrees of
viewing direction, and when those hits are most (``min_hit_ratio``) of the scans that observed
the cell: the hits plus the scans whose rays passed through an occupied voxel of the cell (the
free-space pass saw it free) without hitting the cell. A scan whose rays stopped short of the
cell (occlusion) or missed it between beams observed nothing there and does not count.
Held-out scans' rays do not count (they only estimate ghosts).

Cases, by construction: a car waiting at a light while the ego drives past it is kept (it
stands in place) unless a later scan sees through where it stood; a parked car that leaves is
static while it stood and kept against MOS, and removed by free space where later scans see
through its place (the documented choice: free space has the last word); a slow pedestrian's
cells are seen free before and after it passes, so it is hit in too few of the scans that
observed them; a standstill ego never travels ``min_travel`` nor changes its viewpoint, so a
person walking past a parked sensor is never guarded.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.kernels import kernel
from staticmap.integrator.areas import AreaIndex
from staticmap.integrator.config import PersistenceGuardConfig
from staticmap.integrator.keys import _BITS, _OFFSET, unpack
from staticmap.integrator.keys import cell_keys as keys_of_cells
from staticmap.integrator.pages import PagedArray
from staticmap.integrator.unique import distinct_keys

CELL_AREA_BITS = 8  # areas of 256 cells: 76.8 m with 0.3 m cells


class PersistenceGuard:
    def __init__(self, config: PersistenceGuardConfig, folder: Path | str):
        self.config = config
        self._edges = np.array([config.cell_size, config.cell_size, config.cell_height])
        folder = Path(folder)  # where the cells the drive has left go (areas, pages)
        self.cells = AreaIndex(folder / "areas", "cells", area_bits=CELL_AREA_BITS)
        # Per cell, in pages: scans that hit it, and the scan numbers of its first and last
        # hit (8 bytes instead of the 80 of the state itself: the state is kept once per scan,
        # in ``_states``).
        self._hit_scans = PagedArray(np.int32, folder / "pages", "guard_hits")
        self._first_scan = PagedArray(np.int32, folder / "pages", "guard_first")
        self._last_scan = PagedArray(np.int32, folder / "pages", "guard_last")
        # Scans that saw into a cell and did not hit it: the free-space pass's tally, whole
        # (4 bytes a cell: each process casting adds its own, then they are summed).
        self.free_scans = np.zeros(0, np.int32)
        # time (s), odometer (m) and sensor origin (x, y, z) of each scan added
        self._states = np.zeros((0, 5))
        self.scans = 0
        self.odometer = 0.0
        self._origin: np.ndarray | None = None

    def _paged(self) -> tuple:
        return self.cells, self._hit_scans, self._first_scan, self._last_scan

    def flush(self) -> None:
        """Every changed area and page on disk (another process reads them)."""
        for paged in self._paged():
            paged.flush()

    def add_scan(self, world_points: np.ndarray, origin: np.ndarray, timestamp: float) -> None:
        """Record which cells this scan hits (once per cell), at this time, sensor travel and
        sensor origin."""
        origin = np.asarray(origin, np.float64).reshape(3)
        if self._origin is not None:
            self.odometer += float(np.linalg.norm(origin - self._origin))
        self._origin = origin
        before = len(self.cells)
        # the ids of the distinct cells hit (not those of every point: no sort of them)
        cells = self.cells.insert_sorted(distinct_keys(self.cell_keys(world_points)))
        for paged in self._paged()[1:]:
            paged.resize(len(self.cells))
        if self.scans >= len(self._states):
            self._states = np.resize(self._states, (max(16, 2 * len(self._states)), 5))
        self._states[self.scans] = (float(timestamp), self.odometer, *origin)
        self._first_scan.scatter(cells[cells >= before], self.scans)  # new cells: first hit now
        self._last_scan.scatter(cells, self.scans)
        self._hit_scans.add_at(cells, 1)
        self.scans += 1
        for paged in self._paged():
            paged.advance()

    def clear_free(self) -> None:
        """Forget the seen-free counts (before a free-space pass)."""
        self.free_scans = np.zeros(len(self.cells), np.int32)

    def add_free(self, world_points: np.ndarray, seen_keys: np.ndarray, voxel_size: float) -> None:
        """Count the cells a scan saw into (voxels of them seen free) without hitting them."""
        if len(self.free_scans) < len(self.cells):  # cells added since (scans cast as they come)
            grown = len(self.cells) - len(self.free_scans)
            self.free_scans = np.r_[self.free_scans, np.zeros(grown, np.int32)]
        # In cell keys (the few seen cells, sorted and unique), then ids: the scan's points
        # are only tested against them, not looked up in the index (a hit cell counts as hit).
        seen = np.unique(self.cell_keys((unpack(seen_keys) + 0.5) * voxel_size))
        seen = seen[~_hit(np.asarray(world_points), self._edges, seen)]
        seen = self.cells.lookup(seen)
        self.free_scans[seen[seen >= 0]] += 1

    def cell_keys(self, points: np.ndarray) -> np.ndarray:
        """Key of the guard cell of each point (world frame, metres)."""
        return keys_of_cells(points, self._edges)  # floor(float64 point / edge), one loop

    def viewpoint_change(self, cell: np.ndarray, cell_keys: np.ndarray | None = None) -> np.ndarray:
        """Degrees between the directions the cell was seen from at its first and last hit
        (``cell_keys``: the keys of ``cell``, when the caller has them)."""
        if cell_keys is None:
            cell_keys = self.cells.keys_by_id()[cell]
        centre = (unpack(cell_keys) + 0.5) * self._edges
        first = self._states[self._first_scan.gather(cell)]
        last = self._states[self._last_scan.gather(cell)]
        a, b = centre - first[:, 2:], centre - last[:, 2:]
        cos = (a * b).sum(1) / np.maximum(
            np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1), 1e-9
        )
        return np.degrees(np.arccos(np.clip(cos, -1.0, 1.0)))

    def cell_of_voxels(self, voxel_keys_: np.ndarray, voxel_size: float) -> np.ndarray:
        """Cell id of each map voxel (by its centre); -1 where no scan hit the cell."""
        centres = (unpack(voxel_keys_) + 0.5) * voxel_size
        return self.cells.lookup(self.cell_keys(centres))

    CHUNK_VOXELS = 1 << 18  # voxels decided at once: the temporaries cost ~170 bytes a voxel

    def persistent(self, voxel_keys_: np.ndarray, voxel_size: float) -> np.ndarray:
        """Per voxel: persistently hit in place (see the module docstring), in chunks."""
        result = np.zeros(len(voxel_keys_), bool)
        for start in range(0, len(voxel_keys_), self.CHUNK_VOXELS):
            part = slice(start, start + self.CHUNK_VOXELS)
            result[part] = self._persistent(voxel_keys_[part], voxel_size)
        return result

    def _persistent(self, voxel_keys_: np.ndarray, voxel_size: float) -> np.ndarray:
        return self.persistent_cells(self.cell_keys((unpack(voxel_keys_) + 0.5) * voxel_size))

    def persistent_cells(self, cell_keys: np.ndarray) -> np.ndarray:
        """Per cell key (``cell_keys``): persistently hit in place (the module docstring)."""
        config = self.config
        cell = self.cells.lookup(cell_keys)
        known = cell >= 0
        result = np.zeros(len(cell), bool)
        cell, cell_keys = cell[known], cell_keys[known]
        hits = self._hit_scans.gather(cell)
        free = self.free_scans[cell] if len(self.free_scans) else np.zeros(len(cell))
        span = (
            self._states[self._last_scan.gather(cell), :2]
            - self._states[self._first_scan.gather(cell), :2]
        )  # (time, travel)
        result[known] = (
            (hits >= config.min_hit_scans)
            & (hits >= config.min_hit_ratio * (hits + free))
            & (span[:, 0] >= config.min_span)
            & (span[:, 1] >= config.min_travel)
        )
        result[known] &= self.viewpoint_change(cell, cell_keys) >= config.min_viewpoint_change
        return result


@kernel
def _hit(points, edges, cells):
    """Whether a point falls in each of ``cells`` (sorted cell keys): ``cell_keys`` of every
    point in float64 as numpy computes it, then a binary search of the cells."""
    hit = np.zeros(len(cells), np.bool_)
    for n in range(len(points) if len(cells) else 0):
        i = np.int64(np.floor(np.float64(points[n, 0]) / edges[0]))
        j = np.int64(np.floor(np.float64(points[n, 1]) / edges[1]))
        k = np.int64(np.floor(np.float64(points[n, 2]) / edges[2]))
        key = ((i + _OFFSET) << (2 * _BITS)) | ((j + _OFFSET) << _BITS) | (k + _OFFSET)
        at = np.searchsorted(cells, key)
        if at < len(cells) and cells[at] == key:
            hit[at] = True
    return hit
