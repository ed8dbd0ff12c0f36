"""Exact membership of voxels in a key set by two dense lookups instead of a binary search.

The free-space pass asks, for millions of ray samples per scan, whether a voxel is tracked.
A binary search of the sorted keys costs ~21 cache-missing probes per sample; here it costs two
gathers. Level 1: a grid over the keys' bounding box of blocks (``2**bits`` voxels a side)
holding a block number. Level 2: a boolean table of the voxels of each block that holds a key.
An all-False last block answers for empty blocks, and a ring of empty cells around the box for
blocks outside it (coordinates are clamped onto the ring), so lookups need no masking.
``block_number`` is the compiled lookup of one block the ray kernel (``rays``) runs per block
a ray enters. Memory: 4 bytes per block of the box plus ``8**bits`` bytes per non-empty block; when the box would exceed ``max_cells`` blocks (a long, straight drive), the
block numbers come from a sorted array of block keys instead (slower, bounded by the map).
"""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel
from staticmap.integrator.keys import _BITS, _OFFSET, pack_axes, unpack_axes


class BlockSet:
    CHUNK_KEYS = 1 << 20  # keys packed into block keys at once (the sorted form's temporaries)

    def __init__(
        self, keys: np.ndarray, bits: int = 3, max_cells: int = 1 << 27, word_starts: bool = False
    ):
        """``word_starts``: also ``self.word_starts``, per 8-slot word of the table the index in
        ``keys`` (sorted and unique then) of the word's first key (0 where it holds none): the
        keys of one aligned word (one block, x and y, 8 consecutive z) are consecutive in the
        sorted keys, so a slot's key index is its word's start plus the slots of keys before
        it in the word (int32, 0.5 byte a slot)."""
        if word_starts and bits < 3:  # a word would span rows (other x or y)
            raise ValueError("word_starts needs blocks of 8 voxels a side or more")
        self.bits = bits
        self.size = 1 << bits  # block edge in voxels
        self._coordinates: list[np.ndarray] | None = None  # per block number, on first use
        keys = np.ascontiguousarray(keys, np.int64)
        if len(keys):  # one compiled pass per step below: no per-key temporaries
            low, high = _block_box(keys, bits)
            self.low = [int(v) for v in low]
            self.shape = [int(h) + 1 - int(v) for v, h in zip(low, high)]
        else:
            self.low, self.shape = [0, 0, 0], [0, 0, 0]
        # One empty cell of padding around the box: blocks outside are clamped onto it.
        self.padded = [n + 2 for n in self.shape]
        self.dense = int(np.prod(self.padded)) <= max_cells
        if self.dense:  # number the used cells in grid order: no sort of the keys
            used = np.zeros(int(np.prod(self.padded)), bool)
            _mark_cells(
                keys, bits, np.asarray(self.low, np.int64), np.asarray(self.padded, np.int64), used
            )
            self.count = int(used.sum())  # non-empty blocks; number ``count`` is the empty one
            numbers = np.cumsum(used, dtype=np.int32) - 1
            self.grid = np.where(used, numbers, self.count).astype(np.int32)
        else:
            parts = [keys[i : i + self.CHUNK_KEYS] for i in range(0, len(keys), self.CHUNK_KEYS)]
            self.block_keys = np.unique(
                np.concatenate(
                    [np.unique(pack_axes(*self._blocks(part))) for part in parts]
                    or [np.empty(0, np.int64)]
                )
            )
            self.count = len(self.block_keys)
        self.table = np.zeros((self.count + 1) * self.size**3, bool)
        starts = np.zeros(len(self.table) // 8 if word_starts else 0, np.int32)
        _fill_table(keys, self.table, starts, bits, *self.lookup())
        self.word_starts = starts if word_starts else None

    def take_table(self) -> np.ndarray:
        """The table as uint8 (1 where it holds a key, else 0), handed over in place: the
        caller may write other values (per-slot states) into it, so the set answers no
        ``contains`` from now on (its lookups, slots and word starts stay)."""
        table, self.table = self.table.view(np.uint8), None
        return table

    def _blocks(self, keys: np.ndarray) -> list[np.ndarray]:
        """Block coordinates of ``keys`` per axis (arithmetic shift: floor, also below zero)."""
        return [c >> self.bits for c in unpack_axes(keys)]

    def contains(self, i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Whether each voxel (given by int32 or int64 voxel coordinates) is in the key set."""
        return self.table[self.slots(i, j, k)]

    def slots(self, i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
        """The ``table`` slot of each voxel: its block's number and its place in the block
        (voxels of blocks without keys share the last, empty block's slots)."""
        axes = [np.ascontiguousarray(c, np.int64) for c in (i, j, k)]
        return _slots(*axes, self.bits, *self.lookup())

    def slot_keys(self, slots: np.ndarray) -> np.ndarray:
        """Keys of the voxels at ``slots`` (slots of non-empty blocks), the inverse of ``slots``."""
        b, mask = self.bits, self.size - 1
        numbers, local = slots >> (3 * b), slots & (self.size**3 - 1)
        block = [c[numbers] for c in self._block_coordinates()]
        return pack_axes(
            (block[0] << b) | (local >> (2 * b)),
            (block[1] << b) | ((local >> b) & mask),
            (block[2] << b) | (local & mask),
        )

    def _block_coordinates(self) -> list[np.ndarray]:
        """Block coordinates (int64, per axis) of every block number, computed once."""
        if self._coordinates is None:
            if self.dense:  # numbers follow the used cells in grid order
                cells = np.unravel_index(np.flatnonzero(self.grid < self.count), self.padded)
                self._coordinates = [
                    c.astype(np.int64) + (low - 1) for c, low in zip(cells, self.low)
                ]
            else:
                self._coordinates = list(unpack_axes(self.block_keys))
        return self._coordinates

    def lookup(self) -> tuple:
        """What the compiled ``block_number`` takes after the block coordinates: (dense, low,
        padded, grid, block keys, count), the unused form's array empty."""
        grid = self.grid if self.dense else np.empty(0, np.int32)
        block_keys = np.empty(0, np.int64) if self.dense else self.block_keys
        return (
            self.dense,
            np.asarray(self.low, np.int64),
            np.asarray(self.padded, np.int64),
            grid,
            block_keys,
            self.count,
        )


@kernel
def block_number(bi, bj, bk, dense, low, padded, grid, block_keys, count):
    """``BlockSet.block_numbers`` of one block: the grid's cell (clamped onto its padding
    ring) or a binary search of the sorted block keys; ``count`` where it holds no key."""
    if dense:
        ci = min(max(bi - low[0] + 1, 0), padded[0] - 1)
        cj = min(max(bj - low[1] + 1, 0), padded[1] - 1)
        ck = min(max(bk - low[2] + 1, 0), padded[2] - 1)
        return grid[(ci * padded[1] + cj) * padded[2] + ck]
    key = ((bi + _OFFSET) << (2 * _BITS)) | ((bj + _OFFSET) << _BITS) | (bk + _OFFSET)
    at = np.searchsorted(block_keys, key)
    if at < len(block_keys) and block_keys[at] == key:
        return at
    return count


@kernel
def _slot(i, j, k, bits, dense, low, padded, grid, block_keys, count):
    """``BlockSet.slots`` of one voxel."""
    local = (1 << bits) - 1
    number = block_number(
        i >> bits, j >> bits, k >> bits, dense, low, padded, grid, block_keys, count
    )
    return (number << (3 * bits)) + (
        ((i & local) << (2 * bits)) | ((j & local) << bits) | (k & local)
    )


@kernel
def _unpacked(key):
    """Voxel coordinates (i, j, k) of one key (``keys.unpack_axes``)."""
    mask = (1 << _BITS) - 1
    return (
        ((key >> (2 * _BITS)) & mask) - _OFFSET,
        ((key >> _BITS) & mask) - _OFFSET,
        (key & mask) - _OFFSET,
    )


@kernel
def _block_box(keys, bits):
    """Lowest and highest block coordinates of the keys, per axis."""
    low = np.full(3, np.iinfo(np.int64).max, np.int64)
    high = np.full(3, np.iinfo(np.int64).min, np.int64)
    for key in keys:
        voxel = _unpacked(key)
        for a in range(3):
            low[a] = min(low[a], voxel[a] >> bits)
            high[a] = max(high[a], voxel[a] >> bits)
    return low, high


@kernel
def _mark_cells(keys, bits, low, padded, used):
    for key in keys:
        i, j, k = _unpacked(key)
        cell = (((i >> bits) - low[0] + 1) * padded[1] + (j >> bits) - low[1] + 1) * padded[2]
        used[cell + (k >> bits) - low[2] + 1] = True


@kernel
def _fill_table(keys, table, starts, bits, dense, low, padded, grid, block_keys, count):
    previous = -1  # the word of the key before
    for n in range(len(keys)):
        i, j, k = _unpacked(keys[n])
        slot = _slot(i, j, k, bits, dense, low, padded, grid, block_keys, count)
        table[slot] = True
        if len(starts) and slot >> 3 != previous:  # sorted keys: a word's come together
            starts[slot >> 3] = n
            previous = slot >> 3


@kernel
def _slots(i, j, k, bits, dense, low, padded, grid, block_keys, count):
    out = np.empty(len(i), np.int64)
    for n in range(len(i)):
        out[n] = _slot(i[n], j[n], k[n], bits, dense, low, padded, grid, block_keys, count)
    return out
