"""The CPU grid sample in compiled loops: what ``grid.grid_sample_torch`` computes, bit for bit.

A labelling window holds ~970k points in ~70k voxels at 0.25 m; ``torch.unique`` sorted all
970k 64-bit voxel keys. Here the keys (those of ``grid.voxel_key``) go into an open-addressing
hash table that numbers the distinct voxels as they first appear (it grows with the voxels, so
it stays in the cache: 2^18 int32 slots for a window; a point in the voxel of the point before
it, as most LiDAR neighbours are, skips the lookup). Only the distinct keys are sorted; every
point's voxel number is then mapped to its rank in key order. The kept point of a voxel is its
member that comes first in ``perm``, as in the torch code. A cell is ``floor(coord / size)``
in float32, as torch divides a float32 tensor by a Python float; the per-sample minimum cell
is ``floor(min coord / size)`` (division and floor are monotonic), so no (N, 3) cell array is
made. (An LSD radix sort of all keys cost more than ``torch.unique``: its scatters miss the
cache.)
"""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel
from mambamos.kernels.hashing import grown_table, number_key


@kernel
def cell_bounds(coord, size, batch, samples):
    """(min cell, max cell) per batch sample, (S, 3) int64 each (S = 1 when ``samples`` is 0)."""
    rows = max(samples, 1)
    low = np.full((rows, 3), np.inf, dtype=np.float32)
    high = np.full((rows, 3), -np.inf, dtype=np.float32)
    for i in range(coord.shape[0]):
        b = batch[i] if samples else 0
        for a in range(3):
            c = coord[i, a]
            low[b, a] = min(low[b, a], c)
            high[b, a] = max(high[b, a], c)
    mins = np.zeros((rows, 3), dtype=np.int64)
    maxs = np.zeros((rows, 3), dtype=np.int64)
    for b in range(rows):
        for a in range(3):
            if low[b, a] <= high[b, a]:  # a sample with points
                mins[b, a] = np.int64(np.floor(low[b, a] / size))
                maxs[b, a] = np.int64(np.floor(high[b, a] / size))
    return mins, maxs


@kernel
def _cell(coord, i, a, size, low):
    return np.int64(np.floor(coord[i, a] / size)) - low


@kernel
def sample_voxels(coord, size, batch, samples, mins, perm):
    """(index, inverse, counts, grid_coord of the kept points) of ``grid_sample``: voxels in
    (batch, x, y, z) key order, ``inverse`` the voxel of every point, ``index[v]`` the member
    of v that comes first in ``perm``. Cells must lie in [0, 2**20) (the caller checks)."""
    n = coord.shape[0]
    bits = 12
    table = np.full(1 << bits, -1, dtype=np.int32)  # slot -> voxel number (first-seen order)
    unique = np.empty(n, dtype=np.int64)
    first_seen = np.empty(n, dtype=np.int64)
    voxels = 0
    previous, previous_voxel = -1, -1
    for i in range(n):
        b = batch[i] if samples else 0
        key = (
            (_cell(coord, i, 0, size, mins[b, 0]) << 40)
            | (_cell(coord, i, 1, size, mins[b, 1]) << 20)
            | _cell(coord, i, 2, size, mins[b, 2])
            | (np.int64(b) << 60)
        )
        if key == previous:
            first_seen[i] = previous_voxel
            continue
        if 2 * voxels >= table.shape[0]:  # at most half full: short probe runs
            table, bits = grown_table(table, unique, voxels)
        v, voxels = number_key(table, bits, unique, voxels, key)
        first_seen[i] = v
        previous, previous_voxel = key, v
    rank = np.empty(voxels, dtype=np.int64)
    rank[np.argsort(unique[:voxels])] = np.arange(voxels)  # keys are distinct: any sort is stable
    inverse = np.empty(n, dtype=np.int64)
    counts = np.zeros(voxels, dtype=np.int64)
    for i in range(n):
        v = rank[first_seen[i]]
        inverse[i] = v
        counts[v] += 1
    index = np.full(voxels, -1, dtype=np.int64)
    for j in range(n):
        p = perm[j]
        v = inverse[p]
        if index[v] < 0:
            index[v] = p
    grid_coord = np.empty((voxels, 3), dtype=np.int64)
    for v in range(voxels):
        p = index[v]
        b = batch[p] if samples else 0
        for a in range(3):
            grid_coord[v, a] = _cell(coord, p, a, size, mins[b, a])
    return index, inverse, counts, grid_coord
