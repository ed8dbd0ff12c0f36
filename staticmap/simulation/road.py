"""The road loop: a rounded rectangle centre line parametrised by arc length.

Lateral offsets are positive to the left of the driving direction (counter-clockwise), so
negative offsets lie outside the loop. The cross-section (offsets in metres):
lanes |d| < 6.3 (ego at -1.6, same-direction traffic at -4.7, oncoming at +1.6 / +4.7),
parking 6.3-8.4, curb at 8.4, sidewalk 8.4-12.4 (bike lane at 9.2, walkers at 11.0),
verge beyond, buildings from 14.5.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

EGO_LANE = -1.6
SAME_LANE = -4.7
ONCOMING_LANES = (1.6, 4.7)
PARKING = 7.35
ROAD_EDGE = 6.3
CURB = 8.4
BIKE_LANE = 9.2
WALKWAY = 11.0
SIDEWALK_EDGE = 12.4
BUILDING_LINE = 14.5


class RoadLoop:
    """Centre line of the loop with position, heading and lateral-offset queries."""

    def __init__(self, width: float, height: float, radius: float, spacing: float = 0.05):
        hx, hy, r = width / 2 - radius, height / 2 - radius, radius
        self.corner_radius = radius
        pieces, centres = [], [(hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
        # Straight segments then quarter arcs, counter-clockwise from the right edge's midpoint.
        starts = [(hx + r, -hy), (hx, hy + r), (-hx - r, hy), (-hx, -hy - r)]
        ends = [(hx + r, hy), (-hx, hy + r), (-hx - r, -hy), (hx, -hy - r)]
        for k in range(4):
            (x0, y0), (x1, y1) = starts[k], ends[k]
            n = max(int(np.hypot(x1 - x0, y1 - y0) / spacing), 1)
            f = np.arange(n) / n
            pieces.append(np.stack([x0 + (x1 - x0) * f, y0 + (y1 - y0) * f], 1))
            cx, cy = centres[k]
            n = max(int(np.pi / 2 * r / spacing), 1)
            a = k * np.pi / 2 + np.arange(n) / n * np.pi / 2
            pieces.append(np.stack([cx + r * np.cos(a), cy + r * np.sin(a)], 1))
        self.points = np.concatenate(pieces)
        # Start the parametrisation halfway along the bottom edge, so the drive begins on a straight.
        start = int(np.argmin(np.hypot(self.points[:, 0], self.points[:, 1] + hy + r)))
        self.points = np.roll(self.points, -start, axis=0)
        steps = np.linalg.norm(np.diff(self.points, axis=0, append=self.points[:1]), axis=1)
        self.arc = np.concatenate([[0.0], np.cumsum(steps)[:-1]])
        self.length = float(steps.sum())
        tangent = np.roll(self.points, -1, axis=0) - np.roll(self.points, 1, axis=0)
        self.tangents = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
        self.straight = self._straight_mask(hx, hy)
        self._tree = cKDTree(self.points)

    def _straight_mask(self, hx: float, hy: float) -> np.ndarray:
        x, y = self.points[:, 0], self.points[:, 1]
        return (np.abs(x) <= hx + 1e-6) | (np.abs(y) <= hy + 1e-6)

    def _index(self, s: np.ndarray) -> np.ndarray:
        s = np.mod(s, self.length)
        return np.clip(np.searchsorted(self.arc, s, side="right") - 1, 0, len(self.arc) - 1)

    def frame(self, s, offset=0.0) -> tuple[np.ndarray, np.ndarray]:
        """(xy position, unit tangent) at arc length ``s`` and lateral ``offset``."""
        s = np.asarray(s, dtype=np.float64)
        i = self._index(s)
        frac = (np.mod(s, self.length) - self.arc[i])[..., None]
        tangent = self.tangents[i]
        normal = np.stack([-tangent[..., 1], tangent[..., 0]], -1)
        xy = self.points[i] + tangent * frac + normal * np.asarray(offset)[..., None]
        return xy, tangent

    def is_straight(self, s) -> np.ndarray:
        return self.straight[self._index(np.asarray(s))]

    def lateral_offset(self, xy: np.ndarray) -> np.ndarray:
        """Signed distance of 2-D points from the centre line (positive inside the loop)."""
        _, i = self._tree.query(xy)
        rel = xy - self.points[i]
        tangent = self.tangents[i]
        return tangent[:, 0] * rel[:, 1] - tangent[:, 1] * rel[:, 0]

    def curvature_speed_limit(self, s, lateral_acceleration: float = 2.5) -> np.ndarray:
        """Speed limit so that turns stay below ``lateral_acceleration`` (m/s^2)."""
        straight = self.is_straight(s)
        return np.where(straight, np.inf, np.sqrt(lateral_acceleration * self.corner_radius))
