"""A growing hashed voxel index without Python loops: sorted int64 keys and searchsorted.

Voxel ids are assigned in insertion order, so per-voxel arrays simply grow at the end.
"""

from __future__ import annotations

import numpy as np


class VoxelIndex:
    def __init__(self) -> None:
        self._keys = np.empty(0, np.int64)  # sorted
        self._ids = np.empty(0, np.int64)  # voxel id at each sorted position

    def __len__(self) -> int:
        return len(self._keys)

    def insert(self, keys: np.ndarray) -> np.ndarray:
        """Voxel ids of ``keys``, creating new voxels for unseen keys."""
        unique, inverse = np.unique(np.asarray(keys, dtype=np.int64), return_inverse=True)
        positions = np.searchsorted(self._keys, unique)
        found = positions < len(self._keys)
        found[found] = self._keys[positions[found]] == unique[found]
        ids = np.empty(len(unique), np.int64)
        ids[found] = self._ids[positions[found]]
        new = ~found
        ids[new] = np.arange(len(self._keys), len(self._keys) + int(new.sum()))
        self._keys = np.insert(self._keys, positions[new], unique[new])
        self._ids = np.insert(self._ids, positions[new], ids[new])
        return ids[inverse.reshape(-1)]

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Voxel ids of ``keys``; -1 where a key has no voxel."""
        return lookup_sorted(self._keys, np.asarray(keys, dtype=np.int64), self._ids)

    def keys_by_id(self) -> np.ndarray:
        """The key of every voxel, indexed by voxel id."""
        keys = np.empty(len(self._keys), np.int64)
        keys[self._ids] = self._keys
        return keys


def lookup_sorted(sorted_keys: np.ndarray, keys: np.ndarray, values: np.ndarray | None = None
                  ) -> np.ndarray:
    """Position (or ``values`` entry) of each key in ``sorted_keys``; -1 where absent."""
    positions = np.searchsorted(sorted_keys, keys)
    inside = positions < len(sorted_keys)
    hit = np.zeros(len(keys), bool)
    hit[inside] = sorted_keys[positions[inside]] == keys[inside]
    result = np.full(len(keys), -1, np.int64)
    result[hit] = positions[hit] if values is None else values[positions[hit]]
    return result
