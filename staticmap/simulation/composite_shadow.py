"""Which real points of a composited scan an inserted object had hidden shortly before (disocclusion).

A point of scan ``k`` counts as uncovered when its ray, from scan ``k``'s sensor, passes through an
object where that object stood in one of the ``window - 1`` scans before (its mesh moved into scan
``k``'s frame) in front of the point, while the object in scan ``k`` itself does not hide it. These
points are static background a passing mover has just uncovered: they must not be flagged.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation.composite import FIRST_INSTANCE, CompositedSequence
from staticmap.simulation.composite_rays import MARGIN, _cast


def real_points(labels: np.ndarray) -> np.ndarray:
    """Mask of a composited scan's points that are the background's own (not on an object)."""
    return (np.asarray(labels, np.uint32) >> 16) < FIRST_INSTANCE


def uncovered_mask(
    sequence: CompositedSequence,
    points: np.ndarray,
    labels: np.ndarray,
    index: int,
    window: int = 8,
) -> np.ndarray:
    """Mask of the real points of composited scan ``index`` (``points``, ``labels``) uncovered by a mover."""
    points = np.asarray(points, np.float64)
    mask = np.zeros(len(points), bool)
    real = real_points(labels)
    if index == 0 or not real.any():
        return mask
    r = np.linalg.norm(points[real], axis=1)
    directions = points[real] / np.maximum(r, 1e-9)[:, None]
    to_current = np.linalg.inv(sequence.poses[index])
    behind = np.zeros(int(real.sum()), bool)
    for earlier in range(max(index - window + 1, 0), index):
        vertices, triangles, _, _ = sequence.mesh(earlier)
        if not len(triangles):
            continue
        moved = to_current @ sequence.poses[earlier]
        vertices = vertices @ moved[:3, :3].T + moved[:3, 3]
        t, _, _ = _cast((vertices, triangles), directions)
        behind |= t < r - MARGIN
    mask[np.flatnonzero(real)[behind]] = True
    return mask
