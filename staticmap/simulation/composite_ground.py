"""What composition needs to know of a real background: ground height and where things stand.

Both come from every scan's points in the world frame, binned on an x/y grid: the ground height of
a cell is a low percentile of its points' z, and a cell is taken (a wall, a hedge, a parked car) when
enough of its points stand between 0.3 and 2.5 m above the ground, and seen when the sensor saw its
ground. Inserted objects stand on seen ground and keep clear of taken cells, so that nothing drives
through a real wall or hides behind one (the unseen space behind a facade has no points at all).
Points that may not take a cell (``structure`` False: the ego vehicle's own returns, which follow
the sensor along the whole drive) still tell the ground.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class BackgroundGrid:
    """Ground heights and taken cells of a background, from world-frame points."""

    def __init__(
        self,
        points: np.ndarray,
        cell: float = 1.0,
        min_count: int = 3,
        structure: np.ndarray | None = None,
    ):
        points = np.asarray(points, np.float64).reshape(-1, 3)
        self.cell = cell
        keys = np.floor(points[:, :2] / cell).astype(np.int64)
        unique, inverse = np.unique(keys, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        order = np.lexsort((points[:, 2], inverse))
        counts = np.bincount(inverse, minlength=len(unique))
        starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
        # The 10th percentile of each cell's z (points sorted by cell, then z).
        low = points[order[starts + (counts * 0.1).astype(np.int64)], 2]
        self._ground_keys = unique
        self._ground = low
        self._tree = cKDTree((unique + 0.5) * cell)
        # A neighbourhood's ground: the lowest cell within 3 m, so that a cell under a wall or a
        # car (no ground seen there) takes the street's height.
        neighbours = self._tree.query_ball_point((unique + 0.5) * cell, r=3.0)
        self._ground = np.array([low[n].min() for n in neighbours])
        above = points[:, 2] - self._ground[inverse]
        standing = (above > 0.3) & (above < 2.5)
        if structure is not None:
            standing &= np.asarray(structure, bool).reshape(-1)
        taken = np.bincount(inverse[standing], minlength=len(unique)) >= min_count
        # Centres of taken cells (a far dummy when none is, so that queries need no special case).
        centres = (unique[taken] + 0.5) * cell
        self._taken = cKDTree(centres if len(centres) else np.array([[1e9, 1e9]]))
        on_ground = np.bincount(inverse[np.abs(above) < 0.3], minlength=len(unique)) >= 1
        self._seen = np.sort(_code(unique[on_ground]))

    def ground(self, xy: np.ndarray) -> np.ndarray:
        """Ground height at x/y points (the nearest cell with points)."""
        _, nearest = self._tree.query(np.atleast_2d(xy))
        return self._ground[nearest]

    def clearance(self, xy: np.ndarray) -> np.ndarray:
        """Distance from x/y points to the nearest taken cell's square (0 inside one; the square's
        half diagonal is taken off its centre's distance, so that this never overstates)."""
        distance, _ = self._taken.query(np.atleast_2d(xy))
        return np.maximum(distance - 0.71 * self.cell, 0.0)

    def seen(self, xy: np.ndarray) -> np.ndarray:
        """Whether the sensor saw the ground in the cells of x/y points."""
        codes = _code(np.floor(np.atleast_2d(xy) / self.cell).astype(np.int64))
        if not len(self._seen):
            return np.zeros(len(codes), bool)
        at = np.minimum(np.searchsorted(self._seen, codes), len(self._seen) - 1)
        return self._seen[at] == codes


def _code(keys: np.ndarray) -> np.ndarray:
    """One integer per cell (x, y) index pair."""
    return keys[:, 0] * (1 << 32) + keys[:, 1]
