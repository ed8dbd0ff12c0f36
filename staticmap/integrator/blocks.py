"""Exact membership of voxels in a key set by two dense lookups instead of a binary search.

The free-space pass asks, for millions of ray samples per scan, whether a voxel is tracked.
A binary search of the sorted keys costs ~21 cache-missing probes per sample; here it costs two
gathers. Level 1: a grid over the keys' bounding box of blocks (``2**bits`` voxels a side)
holding a block number. Level 2: a boolean table of the voxels of each block that holds a key.
An all-False last block answers for empty blocks, and a ring of empty cells around the box for
blocks outside it (coordinates are clamped onto the ring), so lookups need no masking. Per
cell, a mask of which of the 2 x 2 x 2 blocks from it hold keys tests a ray segment's box in
one lookup (``touches``). Memory: 5 bytes per block of the box plus ``8**bits`` bytes per
non-empty block; when the box would exceed ``max_cells`` blocks (a long, straight drive), the
block numbers come from a sorted array of block keys instead (slower, bounded by the map).
"""

from __future__ import annotations

import numpy as np

from staticmap.integrator.keys import Axes, pack_axes, unpack_axes
from staticmap.integrator.voxels import lookup_sorted


class BlockSet:
    CHUNK_KEYS = 1 << 20  # keys unpacked at once: the temporaries of 4 M keys were 380 MB

    def __init__(self, keys: np.ndarray, bits: int = 3, max_cells: int = 1 << 27):
        self.bits = bits
        self.size = 1 << bits  # block edge in voxels
        self._coordinates: list[np.ndarray] | None = None  # per block number, on first use
        keys = np.asarray(keys, np.int64)
        parts = [keys[i:i + self.CHUNK_KEYS] for i in range(0, len(keys), self.CHUNK_KEYS)]
        if len(keys):
            ranges = [[(int(b.min()), int(b.max())) for b in self._blocks(part)] for part in parts]
            self.low = [min(r[a][0] for r in ranges) for a in range(3)]
            self.shape = [max(r[a][1] for r in ranges) + 1 - self.low[a] for a in range(3)]
        else:
            self.low, self.shape = [0, 0, 0], [0, 0, 0]
        # One empty cell of padding around the box: blocks outside are clamped onto it.
        self.padded = [n + 2 for n in self.shape]
        self.dense = int(np.prod(self.padded)) <= max_cells
        if self.dense:  # number the used cells in grid order: no sort of the keys
            used = np.zeros(int(np.prod(self.padded)), bool)
            for part in parts:
                used[self._cells(*self._blocks(part))] = True
            self.count = int(used.sum())  # non-empty blocks; number ``count`` is the empty one
            numbers = np.cumsum(used, dtype=np.int32) - 1
            self.grid = np.where(used, numbers, self.count).astype(np.int32)
            self.masks = self._grid_corner_masks()
        else:
            self.block_keys = np.unique(np.concatenate(
                [np.unique(pack_axes(*self._blocks(part))) for part in parts] or
                [np.empty(0, np.int64)]))
            self.count = len(self.block_keys)
        self.table = np.zeros((self.count + 1) * self.size ** 3, bool)
        for part in parts:
            coords = unpack_axes(part)
            number = self.block_numbers(*(c >> bits for c in coords)).astype(np.int64)
            self.table[number * self.size ** 3 + self._local(*coords)] = True

    def _blocks(self, keys: np.ndarray) -> list[np.ndarray]:
        """Block coordinates of ``keys`` per axis (arithmetic shift: floor, also below zero)."""
        return [c >> self.bits for c in unpack_axes(keys)]

    def _cells(self, bi: np.ndarray, bj: np.ndarray, bk: np.ndarray) -> np.ndarray:
        """Grid cell of each block (int32 in, int32 out); a padding cell for blocks outside."""
        # Clamping costs one pass per axis; a bounds mask and np.where took twice as long.
        c = [np.asarray(b) - (low - 1) for b, low in zip((bi, bj, bk), self.low)]
        for a in range(3):
            np.clip(c[a], 0, self.padded[a] - 1, out=c[a])
        cells = c[0] * self.padded[1]
        cells += c[1]
        cells *= self.padded[2]
        cells += c[2]
        return cells

    def _local(self, i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
        mask, b = self.size - 1, self.bits
        return ((i & mask) << (2 * b)) | ((j & mask) << b) | (k & mask)

    def block_numbers(self, bi: np.ndarray, bj: np.ndarray, bk: np.ndarray) -> np.ndarray:
        """Number of each block (given by block coordinates); ``count`` where it holds no key."""
        if self.dense:
            return self.grid[self._cells(bi, bj, bk)]
        block_keys = pack_axes(*(np.asarray(b, np.int64) for b in (bi, bj, bk)))
        numbers = lookup_sorted(self.block_keys, block_keys)
        return np.where(numbers < 0, self.count, numbers)

    def occupied(self, bi: np.ndarray, bj: np.ndarray, bk: np.ndarray) -> np.ndarray:
        """Whether each block (given by block coordinates) holds a key."""
        return self.block_numbers(bi, bj, bk) < self.count

    def contains(self, i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
        """Whether each voxel (given by int32 or int64 voxel coordinates) is in the key set."""
        return self.table[self.slots(i, j, k)]

    def slots(self, i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
        """The ``table`` slot of each voxel: its block's number and its place in the block
        (voxels of blocks without keys share the last, empty block's slots)."""
        b = self.bits
        numbers = self.block_numbers(i >> b, j >> b, k >> b).astype(np.int64)
        return numbers * self.size ** 3 + self._local(i, j, k)

    def slot_keys(self, slots: np.ndarray) -> np.ndarray:
        """Keys of the voxels at ``slots`` (slots of non-empty blocks), the inverse of ``slots``."""
        b, mask = self.bits, self.size - 1
        numbers, local = slots >> (3 * b), slots & (self.size ** 3 - 1)
        block = [c[numbers] for c in self._block_coordinates()]
        return pack_axes((block[0] << b) | (local >> (2 * b)), (block[1] << b) | ((local >> b) & mask),
                         (block[2] << b) | (local & mask))

    def _block_coordinates(self) -> list[np.ndarray]:
        """Block coordinates (int64, per axis) of every block number, computed once."""
        if self._coordinates is None:
            if self.dense:  # numbers follow the used cells in grid order
                cells = np.unravel_index(np.flatnonzero(self.grid < self.count), self.padded)
                self._coordinates = [c.astype(np.int64) + (low - 1)
                                     for c, low in zip(cells, self.low)]
            else:
                self._coordinates = list(unpack_axes(self.block_keys))
        return self._coordinates

    def _grid_corner_masks(self) -> np.ndarray:
        """The corner mask (see ``corner_masks``) of every grid cell, from the dense grid."""
        occupied = (self.grid < self.count).reshape(self.padded)
        masks = np.zeros(self.padded, np.uint8)
        n = self.padded
        for c, (di, dj, dk) in enumerate(_CORNERS):
            bit = occupied[di:, dj:, dk:].astype(np.uint8) << c
            masks[:n[0] - di, :n[1] - dj, :n[2] - dk] |= bit  # cells past the grid: empty
        return masks.ravel()

    def corner_masks(self, bi: np.ndarray, bj: np.ndarray, bk: np.ndarray) -> np.ndarray:
        """uint8 per block: bit c set where the block at offset ``_CORNERS[c]`` holds a key."""
        if self.dense:
            return self.masks[self._cells(bi, bj, bk)]
        masks = np.zeros(len(bi), np.uint8)
        for c, (di, dj, dk) in enumerate(_CORNERS):
            masks |= self.occupied(bi + di, bj + dj, bk + dk).astype(np.uint8) << c
        return masks

    def touches(self, first: Axes, last: Axes) -> np.ndarray:
        """Whether the voxel box spanned by ``first`` and ``last`` (per-axis voxel coordinates,
        one box per entry) may hold a key: one of its blocks holds one, or it spans more than
        two blocks along an axis (not checked; kept, to stay exact). One lookup per box: the
        corner mask of its lowest block, against the corners the box reaches."""
        low = [np.minimum(f, l) >> self.bits for f, l in zip(first, last)]
        span = [(np.maximum(f, l) >> self.bits) - b for f, l, b in zip(first, last, low)]
        wide = (span[0] | span[1] | span[2]) > 1
        reach = (span[0] | (span[1] << 1) | (span[2] << 2)) & 7
        return ((self.corner_masks(*low) & _REACHED[reach]) != 0) | wide


# Block offsets of the 2 x 2 x 2 blocks from a box's lowest block; bit a of c: +1 along axis a.
_CORNERS = [(c & 1, c >> 1 & 1, c >> 2 & 1) for c in range(8)]
# _REACHED[r]: the corner bits inside a box reaching one block further along each axis a set in r.
_REACHED = np.array([sum(1 << c for c in range(8) if c & ~r == 0) for r in range(8)], np.uint8)
