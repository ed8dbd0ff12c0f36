"""What composition needs to know of a real background: ground height and where things stand.

Both come from every scan's points in the world frame, binned on an x/y grid: the ground height of
a cell is a low percentile of its points' z, and a cell is taken (a wall, a hedge, a parked car) when
enough of its points stand between 0.3 and 2.5 m above the ground, and seen when the sensor saw its
ground. Inserted objects stand on seen ground and keep clear of taken cells, so that nothing drives
through a real wall or hides behind one (the unseen space behind a facade has no points at all).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree


class BackgroundGrid:
    """Ground heights and taken cells of a background, from world-frame points."""

    def __init__(self, points: np.ndarray, cell: float = 1.0, min_count: int = 3):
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
        taken = np.bincount(inverse[standing], minlength=len(unique)) >= min_count
        self._taken = {tuple(k) for k in unique[taken]}
        on_ground = np.bincount(inverse[np.abs(above) < 0.3], minlength=len(unique)) >= 1
        self._seen = {tuple(k) for k in unique[on_ground]}

    def ground(self, xy: np.ndarray) -> np.ndarray:
        """Ground height at x/y points (the nearest cell with points)."""
        _, nearest = self._tree.query(np.atleast_2d(xy))
        return self._ground[nearest]

    def is_clear(self, xy: np.ndarray, radius: float, seen: bool = True) -> bool:
        """No taken cell lies within ``radius`` of ``xy``, and (``seen``) the ground at ``xy`` was seen."""
        reach = int(np.ceil(radius / self.cell))
        centre = np.floor(np.asarray(xy) / self.cell).astype(np.int64)
        if seen and (int(centre[0]), int(centre[1])) not in self._seen:
            return False
        for dx in range(-reach, reach + 1):
            for dy in range(-reach, reach + 1):
                if (centre[0] + dx, centre[1] + dy) in self._taken:
                    corner = (centre + [dx, dy] + 0.5) * self.cell
                    if np.hypot(*(corner - xy)) <= radius + 0.71 * self.cell:
                        return False
        return True
