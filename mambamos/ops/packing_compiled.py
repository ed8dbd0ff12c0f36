"""Packing positions on the CPU in one compiled pass (``packing.packing``'s, exactly).

An item's column in its group's row is the number of earlier items of the same group: a
running count per group gives it without the stable argsort of the torch form (18 packings a
KITTI-360 window, 22k-70k items each)."""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel


@kernel
def group_positions(group, groups):
    """(position of every item in its group, items per group)."""
    counts = np.zeros(groups, dtype=np.int64)
    position = np.empty(group.shape[0], dtype=np.int64)
    for i in range(group.shape[0]):
        g = group[i]
        position[i] = counts[g]
        counts[g] += 1
    return position, counts
