"""Ground points a mover carries: the wheels and feet that the segmenter takes for ground.

MOS must be much surer to remove a ground point (``ground.mos_margin``): the road comes back
scan after scan and a network flags it at its threshold far more often than with certainty.
But the lowest 0.1-0.3 m of a car or a walker is marked ground or near-ground too, so the
margin kept it in the map as a ghost under every mover. A ground point is *carried* when MOS
flags it at the plain threshold and, in its column of the same scan, MOS also flags a
point of an object above it (not ground itself, ``low``-``high`` metres higher): the flagged
body stands on it. Those points need only the plain threshold. The road beside a mover is in
other columns, and the road under a car is hidden by it.
"""

from __future__ import annotations

import numpy as np

from staticmap.integrator.keys import column_index

LOW, HIGH = 0.05, 2.0  # metres above a ground point where the flagged body must be


def carried_points(
    points: np.ndarray,
    mos_ground: np.ndarray,
    flagged: np.ndarray,
    cell: float,
) -> np.ndarray:
    """(N,) True for the ``mos_ground`` points that are ``flagged`` and have a flagged point
    that is not ``mos_ground`` ``LOW``-``HIGH`` m above them in their ``cell``-metre column."""
    points = np.asarray(points)
    mos_ground, flagged = np.asarray(mos_ground, bool), np.asarray(flagged, bool)
    candidates = mos_ground & flagged
    bodies = ~mos_ground & flagged
    carried = np.zeros(len(points), bool)
    if cell <= 0 or not candidates.any() or not bodies.any():
        return carried
    involved = candidates | bodies
    inverse, count = column_index(points[involved], cell)
    column = np.full(len(points), -1, np.int64)
    column[involved] = inverse
    # the lowest flagged body point of every column
    lowest = np.full(count, np.inf)
    np.minimum.at(lowest, column[bodies], points[bodies, 2])
    height = lowest[column[candidates]] - points[candidates, 2]
    carried[candidates] = (height >= LOW) & (height <= HIGH)
    return carried
