"""Submanifold neighbour pairs on the CPU in a compiled loop: ``sparse.neighbour_pairs``'s
pairs, found in a hash table of the voxels instead of by ``searchsorted`` over sorted keys.

The torch form builds mixed-radix keys of all voxels and of 13 N shifted queries, sorts the
keys and binary-searches every query (0.07 CPU s over the five levels of a KITTI-360 window,
most of it at the 70k-voxel finest level). Here the voxels go into an open-addressing table
(keys ``batch << 60 | (x + 1) << 40 | (y + 1) << 20 | (z + 1)``) and each voxel probes its 13
lower neighbours. Pairs come out per offset with rows ascending, as ``torch.nonzero`` gives
them, so the result is the torch form's exactly (for distinct voxels, as every level's are).
"""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel
from mambamos.kernels.hashing import hash_slot


@kernel
def _key(x, y, z, b):
    return (b << 60) | ((x + 1) << 40) | ((y + 1) << 20) | (z + 1)


@kernel
def lower_neighbours(grid, batch, offsets):
    """(rows, sources, starts): for offset k (of ``offsets``, (K, 3)) the pairs are
    ``rows[starts[k]:starts[k + 1]]`` (ascending) and the matching ``sources``, the voxel at
    ``grid[row] + offsets[k]`` in the same batch sample."""
    n = grid.shape[0]
    bits = 4
    while (1 << bits) < 2 * n:
        bits += 1
    mask = (1 << bits) - 1
    table = np.full(1 << bits, -1, dtype=np.int32)
    keys = np.empty(n, dtype=np.int64)
    for i in range(n):
        key = _key(grid[i, 0], grid[i, 1], grid[i, 2], batch[i])
        keys[i] = key
        slot = hash_slot(key, bits)
        while table[slot] >= 0 and keys[table[slot]] != key:
            slot = (slot + 1) & mask
        if table[slot] < 0:  # a repeated voxel keeps its first row
            table[slot] = i
    count = offsets.shape[0]
    found = np.full((count, n), -1, dtype=np.int64)
    starts = np.zeros(count + 1, dtype=np.int64)
    for i in range(n):
        for k in range(count):
            key = _key(
                grid[i, 0] + offsets[k, 0],
                grid[i, 1] + offsets[k, 1],
                grid[i, 2] + offsets[k, 2],
                batch[i],
            )
            slot = hash_slot(key, bits)
            while True:
                j = table[slot]
                if j < 0:
                    break
                if keys[j] == key:
                    found[k, i] = j
                    starts[k + 1] += 1
                    break
                slot = (slot + 1) & mask
    for k in range(count):
        starts[k + 1] += starts[k]
    rows = np.empty(starts[count], dtype=np.int64)
    sources = np.empty(starts[count], dtype=np.int64)
    for k in range(count):
        at = starts[k]
        for i in range(n):
            if found[k, i] >= 0:
                rows[at] = i
                sources[at] = found[k, i]
                at += 1
    return rows, sources, starts
