"""``np.unique(keys, return_inverse=True)`` of a scan's voxel keys without sorting every key.

A 64-beam scan has ~120k points in ~50k voxels (and ~10k guard cells); ``np.unique`` argsorts
all 120k int64 keys, twice a scan (the voxel index and the guard's cells), which was a third
of ``add_scan``. Here the keys go into an open-addressing hash table that numbers the distinct
keys as they first appear (grown as it fills, so it stays in the cache; a key equal to the one
before it, as neighbouring LiDAR points mostly are, skips the lookup); only the distinct keys
are sorted, and every key's number is mapped to its rank. Same arrays as ``np.unique``, bit for
bit (the keys are distinct, so any sort gives the same order). The hash is the network's
voxel hash (``mambamos.kernels.hashing``).
"""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel
from mambamos.kernels.hashing import grown_table, number_key


def unique_inverse(keys: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(sorted distinct keys, the position of each key among them): ``np.unique``'s."""
    keys = np.ascontiguousarray(keys, np.int64).reshape(-1)
    distinct, first_seen = _number(keys)
    order = np.argsort(distinct)
    rank = np.empty(len(order), np.int64)
    rank[order] = np.arange(len(order))
    return distinct[order], rank[first_seen]


def distinct_keys(keys: np.ndarray) -> np.ndarray:
    """The sorted distinct keys (``np.unique(keys)``): only the distinct ones sorted."""
    return np.sort(_number(np.ascontiguousarray(keys, np.int64).reshape(-1))[0])


@kernel
def _number(keys):
    """(distinct keys in first-seen order, the number of each key's distinct key)."""
    bits = 12
    table = np.full(1 << bits, -1, np.int32)  # slot -> number
    distinct = np.empty(keys.shape[0], np.int64)
    first_seen = np.empty(keys.shape[0], np.int64)
    count = 0
    previous, previous_number = np.int64(0), -1
    for i in range(keys.shape[0]):
        key = keys[i]
        if previous_number >= 0 and key == previous:
            first_seen[i] = previous_number
            continue
        if 2 * count >= table.shape[0]:  # at most half full: short probe runs
            table, bits = grown_table(table, distinct, count)
        v, count = number_key(table, bits, distinct, count, key)
        first_seen[i] = v
        previous, previous_number = key, v
    return distinct[:count].copy(), first_seen
