"""Free-space samples along the rays of one scan, as DUFOMap marks misses, in one compiled loop.

A ray runs from the sensor origin to its hit. Its last ``sensor_noise`` metres are left out
(range noise must not free the surface the ray hit) and it is cut at ``free_space_range``.
Samples are spaced ``ray_step`` voxels apart. Work is in voxel units, float32, per axis: a
sample's voxel is floor(origin + direction * t) with t = (s + 0.5) * step, each operation
rounded to float32 as numpy rounds it (numba fuses no multiply-add by default), so the voxels
are those of the former numpy chunks bit for bit (``benchmarks/check_free_space.py`` keeps
that form as its reference).

Each sample looks up its block's number (``BlockSet``; once per block the ray enters, as
consecutive samples mostly share it) and turns its slot's state from ``TRACKED`` to ``SEEN``;
untracked slots (state 0, the empty block's included) stay 0. The update has no branch: on
real scans a sample's tracked-or-not is unpredictable, and a mispredicted branch per sample
cost more than the lookup (a block filter of ray segments, the numpy form's, did too: it
kept 72 % of a KITTI-360 scan's 11.8 M samples). Compiled with numba (``cache=True``: once per
install, about 1.5 CPU s, then loaded from ``__pycache__``: about 0.25 CPU s to import numba
and 0.45 s for the first call, most of it numba's BLAS check importing scipy.linalg).
"""

from __future__ import annotations

import numpy as np

from staticmap.integrator.blocks import BlockSet, block_number
from staticmap.integrator.config import IntegratorConfig
from staticmap.kernels import kernel

TRACKED, SEEN = 1, 3  # slot states (one byte a slot: one read per sample)


def rays_of(origin: np.ndarray, points: np.ndarray,
            config: IntegratorConfig) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(origin in voxels float32 (3,), unit directions float32 (n, 3), samples per ray int64)
    of the rays with at least one sample."""
    voxel = config.voxel_size
    origin = np.asarray(origin, dtype=np.float64).reshape(3)
    rays = (np.asarray(points, dtype=np.float64)[:: config.ray_stride] - origin) / voxel
    ranges = np.linalg.norm(rays, axis=1)
    lengths = np.minimum(ranges - config.sensor_noise / voxel, config.free_space_range / voxel)
    usable = lengths > config.ray_step
    unit = (rays[usable] / ranges[usable, None]).astype(np.float32)
    counts = np.floor(lengths[usable] / config.ray_step).astype(np.int64)
    return (origin / voxel).astype(np.float32), unit, counts


def mark_free_space(origin: np.ndarray, points: np.ndarray, config: IntegratorConfig,
                    blocks: BlockSet, state: np.ndarray) -> np.ndarray:
    """Set ``state[slot]`` (uint8 per ``blocks.table`` slot: ``TRACKED`` where the table holds
    a voxel, else 0, no slot ``SEEN``) to ``SEEN`` for every tracked voxel a free-space sample
    of this scan falls in; returns those slots, sorted (the caller sets them back)."""
    origin_voxels, unit, counts = rays_of(origin, points, config)
    _mark(origin_voxels, unit, counts, np.float32(config.ray_step), state, blocks.bits,
          *blocks.lookup())
    return np.flatnonzero(state == SEEN)  # one pass over 1 byte a slot: cheaper than a list


@kernel
def _floor(x):
    """floor of a float32 as int64 (exact below 2**24: voxel coordinates are below 2**20),
    without libm's floorf call: truncate, then step down below zero."""
    i = np.int64(x)
    return i - 1 if x < np.float32(i) else i


@kernel
def _mark(origin, unit, counts, step, state, bits, dense, low, padded, grid, block_keys, count):
    block_voxels = 1 << (3 * bits)
    local = (1 << bits) - 1
    ox, oy, oz = origin[0], origin[1], origin[2]
    half = np.float32(0.5)
    for ray in range(len(counts)):
        dx, dy, dz = unit[ray, 0], unit[ray, 1], unit[ray, 2]
        bi, bj, bk, number = 0, 0, 0, -1  # no block yet
        for sample in range(counts[ray]):
            t = (np.float32(sample) + half) * step
            i, j, k = _floor(ox + dx * t), _floor(oy + dy * t), _floor(oz + dz * t)
            if number < 0 or (i >> bits) != bi or (j >> bits) != bj or (k >> bits) != bk:
                bi, bj, bk = i >> bits, j >> bits, k >> bits
                number = block_number(bi, bj, bk, dense, low, padded, grid, block_keys, count)
            slot = number * block_voxels + (((i & local) << (2 * bits)) | ((j & local) << bits)
                                            | (k & local))
            state[slot] |= (state[slot] & TRACKED) << 1  # TRACKED (1) -> SEEN (3); 0 stays 0
