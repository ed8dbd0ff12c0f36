"""A growing hashed voxel index without Python loops: sorted int64 keys and searchsorted.

Voxel ids are assigned in insertion order, so per-voxel arrays simply grow at the end.
New keys go to a small sorted delta; once the delta holds more than ``MERGE_SHARE`` of the
main array it is merged into it in place (the main arrays keep spare capacity and grow by
``ndarray.resize``, a realloc), so a scan costs O(its keys + delta), not a copy of the whole
index, and the merge needs no second copy of the index (12 bytes a voxel: int64 key, int32 id).
"""

from __future__ import annotations

import numpy as np

MAX_VOXELS = 2**31 - 1  # ids are int32 (as in the store)


class VoxelIndex:
    MERGE_SHARE = 0.125  # each voxel is moved about 1 / share times over the index's growth
    MIN_DELTA = 1 << 16  # below this a delta costs less to search than to merge
    MERGE_CHUNK = 1 << 20  # main entries moved at once by the merge (bounds its temporaries)

    def __init__(self) -> None:
        self._keys = np.empty(0, np.int64)  # sorted in [:_size]; spare capacity after it
        self._ids = np.empty(0, np.int32)  # voxel id at each sorted position
        self._size = 0
        self._delta_keys = np.empty(0, np.int64)  # sorted, not in the main array
        self._delta_ids = np.empty(0, np.int32)

    def __len__(self) -> int:
        return self._size + len(self._delta_keys)

    def __getstate__(self) -> dict:
        """Pickled without the spare capacity."""
        state = dict(self.__dict__)
        state["_keys"], state["_ids"] = self._keys[: self._size], self._ids[: self._size]
        return state

    def __setstate__(self, state: dict) -> None:
        self.__dict__.update(state)
        self._keys, self._ids = self._keys.copy(), self._ids.copy()  # own their data: resizable

    def insert(self, keys: np.ndarray) -> np.ndarray:
        """Voxel ids of ``keys``, creating new voxels for unseen keys."""
        unique, inverse = np.unique(np.asarray(keys, dtype=np.int64), return_inverse=True)
        ids = self.lookup(unique)
        new = ids < 0
        count = int(new.sum())
        if len(self) + count > MAX_VOXELS:
            raise OverflowError(f"more than {MAX_VOXELS} voxels: the index's ids are int32")
        ids[new] = np.arange(len(self), len(self) + count)
        self.add(unique[new], ids[new])
        return ids[inverse.reshape(-1)]

    def add(self, keys: np.ndarray, ids: np.ndarray) -> None:
        """Add sorted unique ``keys``, none of them in the index yet, with these voxel ids
        (an ``AreaIndex`` gives the ids of the whole map)."""
        if not len(keys):
            return
        positions = np.searchsorted(self._delta_keys, keys)
        self._delta_keys = np.insert(self._delta_keys, positions, keys)
        self._delta_ids = np.insert(self._delta_ids, positions, np.asarray(ids, np.int32))
        if len(self._delta_keys) > max(self.MIN_DELTA, self.MERGE_SHARE * self._size):
            self._merge()

    def _merge(self) -> None:
        """Move the delta into the main arrays, in place: main entries move up by the number
        of delta keys below them, from the top down, so no entry is overwritten before it moved."""
        keys, ids = self._delta_keys, self._delta_ids
        size, total = self._size, self._size + len(keys)
        self._keys, self._ids = (
            with_room(self._keys, total, 1024),
            with_room(self._ids, total, 1024),
        )
        delta_positions = np.searchsorted(self._keys[:size], keys) + np.arange(len(keys))
        for stop in range(size, 0, -self.MERGE_CHUNK):
            start = max(0, stop - self.MERGE_CHUNK)
            moved = self._keys[start:stop].copy()
            target = np.arange(start, stop) + np.searchsorted(keys, moved)
            self._ids[target] = self._ids[start:stop].copy()
            self._keys[target] = moved
        self._keys[delta_positions], self._ids[delta_positions] = keys, ids
        self._size = total
        self._delta_keys, self._delta_ids = np.empty(0, np.int64), np.empty(0, np.int32)

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Voxel ids of ``keys``; -1 where a key has no voxel."""
        keys = np.asarray(keys, dtype=np.int64)
        ids = lookup_sorted(self._keys[: self._size], keys, self._ids[: self._size])
        if len(self._delta_keys):
            missing = np.flatnonzero(ids < 0)
            ids[missing] = lookup_sorted(self._delta_keys, keys[missing], self._delta_ids)
        return ids

    def sorted_keys(self) -> tuple[np.ndarray, np.ndarray]:
        """(keys in ascending order, the voxel id of each): the delta merged in first."""
        if len(self._delta_keys):
            self._merge()
        return self._keys[: self._size], self._ids[: self._size]

    def keys_by_id(self) -> np.ndarray:
        """The key of every voxel, indexed by voxel id."""
        keys = np.empty(len(self), np.int64)
        keys[self._ids[: self._size]] = self._keys[: self._size]
        keys[self._delta_ids] = self._delta_keys
        return keys


def grown(array: np.ndarray, capacity: int) -> np.ndarray:
    """``array`` resized to ``capacity`` entries (1-D; kept entries first, new ones zero): in
    place (realloc) when nothing else refers to it (numpy checks), else copied."""
    try:
        array.resize(capacity)
        return array
    except ValueError:  # a view of it is alive (sorted_keys' caller), or it does not own its data
        pass
    copy = np.zeros(capacity, array.dtype)
    kept = min(capacity, len(array))
    copy[:kept] = array[:kept]
    return copy


def with_room(array: np.ndarray, needed: int, minimum: int = 0) -> np.ndarray:
    """``array`` with at least ``needed`` entries: as it is when it has them, else ``grown`` by
    half its size at least (so appending costs amortised O(1) an entry, not a copy a call)."""
    if needed <= len(array):
        return array
    return grown(array, max(needed, len(array) * 3 // 2, minimum))


def lookup_sorted(
    sorted_keys: np.ndarray, keys: np.ndarray, values: np.ndarray | None = None
) -> np.ndarray:
    """Position (or ``values`` entry) of each key in ``sorted_keys``; -1 where absent."""
    positions = np.searchsorted(sorted_keys, keys)
    inside = positions < len(sorted_keys)
    hit = np.zeros(len(keys), bool)
    hit[inside] = sorted_keys[positions[inside]] == keys[inside]
    result = np.full(len(keys), -1, np.int64)
    result[hit] = positions[hit] if values is None else values[positions[hit]]
    return result
