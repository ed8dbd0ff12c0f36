"""Serialization keys on the CPU in compiled loops, bit for bit those of ``serialization``'s
torch code (z-order and Skilling's Hilbert index), one pass over the voxels instead of ~10
whole-array torch operations per bit level (0.03 CPU s a KITTI-360 window in torch)."""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel


@kernel
def _interleave(x, y, z, depth):
    key = np.int64(0)
    for i in range(depth):
        key |= ((x >> i) & 1) << (3 * i + 2)
        key |= ((y >> i) & 1) << (3 * i + 1)
        key |= ((z >> i) & 1) << (3 * i)
    return key


@kernel
def z_order_keys(grid, depth, ix, iy):
    """Morton keys of (N, 3) int64 ``grid`` with columns (ix, iy, 2) as (x, y, z)."""
    keys = np.empty(grid.shape[0], dtype=np.int64)
    for n in range(grid.shape[0]):
        keys[n] = _interleave(grid[n, ix], grid[n, iy], grid[n, 2], depth)
    return keys


@kernel
def hilbert_keys(grid, depth, ix, iy):
    """Hilbert keys (``serialization.hilbert_key``) of columns (ix, iy, 2) as (x, y, z)."""
    keys = np.empty(grid.shape[0], dtype=np.int64)
    axes = np.empty(3, dtype=np.int64)
    for n in range(grid.shape[0]):
        axes[0], axes[1], axes[2] = grid[n, ix], grid[n, iy], grid[n, 2]
        q = np.int64(1) << (depth - 1)
        while q > 1:
            p = q - 1
            for i in range(3):
                if axes[i] & q:  # invert the low bits of axis 0
                    axes[0] ^= p
                else:  # exchange them with axis i
                    swap = (axes[0] ^ axes[i]) & p
                    axes[0] ^= swap
                    axes[i] ^= swap
            q >>= 1
        gray = _interleave(axes[0], axes[1], axes[2], depth)
        shift = 1
        while shift < 3 * depth:  # Gray code -> binary
            gray ^= gray >> shift
            shift <<= 1
        keys[n] = gray
    return keys
