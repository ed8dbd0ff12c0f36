"""The CPU grid sample in compiled loops: what ``grid.grid_sample``'s torch code computes, bit for bit.

A labelling window holds ~970k points in ~70k voxels at 0.25 m; ``torch.unique`` sorted all
970k 64-bit voxel keys. Here the keys (those of ``grid.voxel_key``) go into an open-addressing
hash table of about 2n slots, which numbers the distinct voxels as they first appear; only
those few are sorted, and every point's voxel number is then mapped to its rank in key order.
The kept point of a voxel is its member that comes first in ``perm``, as in the torch code.
(An LSD radix sort of all keys cost more than torch.unique: its scatter passes miss the cache.)
"""

from __future__ import annotations

import numpy as np
from numba import njit

HASH = np.uint64(0x9E3779B97F4A7C15)  # Fibonacci hashing: odd, spreads neighbouring keys


@njit(cache=True, nogil=True)
def grid_cells(coord, size, batch, samples):
    """``floor(coord / size)`` (float32 division, as torch divides a float32 tensor by a scalar)
    minus each batch sample's minimum; (N, 3) int64."""
    n = coord.shape[0]
    cells = np.empty((n, 3), dtype=np.int64)
    mins = np.full((max(samples, 1), 3), np.iinfo(np.int64).max, dtype=np.int64)
    for i in range(n):
        b = batch[i] if samples else 0
        for a in range(3):
            c = np.int64(np.floor(coord[i, a] / size))
            cells[i, a] = c
            if c < mins[b, a]:
                mins[b, a] = c
    for i in range(n):
        b = batch[i] if samples else 0
        for a in range(3):
            cells[i, a] -= mins[b, a]
    return cells


@njit(cache=True, nogil=True)
def sample_voxels(cells, batch, samples, perm):
    """(index, inverse, counts) of ``grid_sample``: voxels in (batch, x, y, z) order, ``inverse``
    the voxel of every point, ``index[v]`` the member of v that comes first in ``perm``.
    ``cells`` must lie in [0, 2**20) (the caller checks)."""
    n = cells.shape[0]
    bits = 4
    while (1 << bits) < 2 * n:
        bits += 1
    mask = (1 << bits) - 1
    table = np.full(1 << bits, -1, dtype=np.int64)  # slot -> voxel number (first-seen order)
    unique = np.empty(n, dtype=np.int64)
    first_seen = np.empty(n, dtype=np.int64)
    voxels = 0
    for i in range(n):
        b = batch[i] if samples else 0
        key = (cells[i, 0] << 40) | (cells[i, 1] << 20) | cells[i, 2] | (b << 60)
        slot = np.int64((np.uint64(key) * HASH) >> np.uint64(64 - bits))
        while True:
            v = table[slot]
            if v < 0:
                table[slot] = voxels
                unique[voxels] = key
                first_seen[i] = voxels
                voxels += 1
                break
            if unique[v] == key:
                first_seen[i] = v
                break
            slot = (slot + 1) & mask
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
    return index, inverse, counts
