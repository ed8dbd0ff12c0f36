"""Free-space samples along the rays of one scan, as DUFOMap marks misses, in one compiled loop.

A ray runs from the sensor origin to its hit. Its last ``sensor_noise`` metres are left out
(range noise must not free the surface the ray hit), plus the ray's own end tolerance where the
caller gives one (``extra``, metres per point: ``integrator.tolerance``), and it is cut at
``free_space_range``. Voxels with the ``GROUND`` state bit are only marked by rays that end at
least ``ground.margin`` below them (their voxel z): a ray that grazes the ground on its way to
farther ground never clears it, one that passes under a "ground" voxel seen higher up does.
Samples are spaced ``ray_step`` voxels apart. Work is in voxel units, float32, per axis: a
sample's voxel is floor(origin + direction * t) with t = (s + 0.5) * step, each operation
rounded to float32 as numpy rounds it (numba fuses no multiply-add by default), so the voxels
are those of the former numpy chunks bit for bit (``benchmarks/check_free_space.py`` keeps
that form as its reference). The rays themselves (unit directions, samples per ray) are
computed in a compiled pass too (``compiled_rays``), bit for bit numpy's ``rays_of``.

Each sample looks up its block's number (``BlockSet``; once per block the ray enters, as
consecutive samples mostly share it) and turns its slot's state from ``TRACKED`` to ``SEEN``;
untracked slots (state 0, the empty block's included) stay 0. The update has no branch: on
real scans a sample's tracked-or-not is unpredictable, and a mispredicted branch per sample
cost more than the lookup (a block filter of ray segments, the numpy form's, did too: it
kept 72 % of a KITTI-360 scan's 11.8 M samples). A ``mambamos.kernels`` kernel: compiled
ahead of time by ``staticmap compile-kernels`` (no numba in the process), else by numba's JIT
(about 0.4 CPU s to import numba and 0.5 s for the first call, most of it numba's BLAS check
importing scipy.linalg).
"""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel
from staticmap.integrator.blocks import BlockSet, block_number
from staticmap.integrator.config import IntegratorConfig

TRACKED, SEEN = 1, 3  # slot states (one byte a slot: one read per sample)
GROUND = 8  # state bit of ground voxels (beside seen.OCCUPIED = 4)


def rays_of(
    origin: np.ndarray,
    points: np.ndarray,
    config: IntegratorConfig,
    extra: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(origin in voxels float32 (3,), unit directions float32 (n, 3), samples per ray int64,
    the voxel z of each ray's end int64) of the rays with at least one sample; ``extra``:
    metres per point left out before the end beside ``sensor_noise``."""
    voxel = config.voxel_size
    origin = np.asarray(origin, dtype=np.float64).reshape(3)
    points = np.asarray(points, dtype=np.float64)[:: config.ray_stride]
    extra = _extra(extra, len(points) * config.ray_stride)[:: config.ray_stride]
    rays = (points - origin) / voxel
    ranges = np.linalg.norm(rays, axis=1)
    lengths = np.minimum(
        ranges - (config.sensor_noise + extra) / voxel, config.free_space_range / voxel
    )
    usable = lengths > config.ray_step
    unit = (rays[usable] / ranges[usable, None]).astype(np.float32)
    counts = np.floor(lengths[usable] / config.ray_step).astype(np.int64)
    ends = np.floor(points[usable, 2] / voxel).astype(np.int64)
    return (origin / voxel).astype(np.float32), unit, counts, ends


def _extra(extra: np.ndarray | None, count: int) -> np.ndarray:
    return np.zeros(count) if extra is None else np.ascontiguousarray(extra, np.float64)


def compiled_rays(
    origin: np.ndarray,
    points: np.ndarray,
    config: IntegratorConfig,
    extra: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``rays_of`` in one compiled pass, bit for bit (the same float64 operations in the same
    order, the norm's sum as numpy's reduction adds: (x² + y²) + z²), without its five
    temporaries of the scan's size."""
    voxel = config.voxel_size
    origin = np.asarray(origin, dtype=np.float64).reshape(3)
    unit, counts, ends = _rays(
        np.ascontiguousarray(points),
        _extra(extra, len(points)),
        config.ray_stride,
        origin,
        voxel,
        config.sensor_noise,
        config.free_space_range / voxel,
        config.ray_step,
    )
    return (origin / voxel).astype(np.float32), unit, counts, ends


def cast_rays(
    origin: np.ndarray,
    points: np.ndarray,
    config: IntegratorConfig,
    blocks: BlockSet,
    state: np.ndarray,
    extra: np.ndarray | None = None,
) -> None:
    """Set the ``SEEN`` bit of ``state[slot]`` (uint8 per ``blocks.table`` slot: with the
    ``TRACKED`` bit where the table holds a voxel, else 0; other bits are left as they are)
    for every tracked voxel a free-space sample of this scan falls in (a ``GROUND`` one only
    from rays ending ``ground.margin`` below it)."""
    origin_voxels, unit, counts, ends = compiled_rays(origin, points, config, extra)
    _mark(
        origin_voxels,
        unit,
        counts,
        ends,
        _margin(config),
        np.float32(config.ray_step),
        state,
        blocks.bits,
        *blocks.lookup(),
    )


def _margin(config: IntegratorConfig) -> int:
    """Voxels a ray's end must lie below a ground voxel to clear it."""
    return int(np.ceil(config.ground.margin / config.voxel_size - 1e-9))


def mark_free_space(
    origin: np.ndarray,
    points: np.ndarray,
    config: IntegratorConfig,
    blocks: BlockSet,
    state: np.ndarray,
    extra: np.ndarray | None = None,
) -> np.ndarray:
    """``cast_rays`` (with the rays of numpy's ``rays_of``: the reference form) on states that
    are ``TRACKED`` or 0; returns the slots it turned ``SEEN``, sorted (the caller sets them
    back)."""
    origin_voxels, unit, counts, ends = rays_of(origin, points, config, extra)
    _mark(
        origin_voxels,
        unit,
        counts,
        ends,
        _margin(config),
        np.float32(config.ray_step),
        state,
        blocks.bits,
        *blocks.lookup(),
    )
    return np.flatnonzero(
        state & ~np.uint8(GROUND) == SEEN
    )  # one pass over 1 byte a slot: cheaper than a list


@kernel
def _rays(points, extra, stride, origin, voxel, noise, reach, step):
    unit = np.empty(((len(points) + stride - 1) // stride, 3), np.float32)
    counts = np.empty(len(unit), np.int64)
    ends = np.empty(len(unit), np.int64)
    used = 0
    for p in range(0, len(points), stride):
        x = (np.float64(points[p, 0]) - origin[0]) / voxel
        y = (np.float64(points[p, 1]) - origin[1]) / voxel
        z = (np.float64(points[p, 2]) - origin[2]) / voxel
        norm = np.sqrt((x * x + y * y) + z * z)
        length = norm - (noise + extra[p]) / voxel
        if reach < length:  # np.minimum; a NaN length stays NaN (not usable)
            length = reach
        if length > step:
            unit[used, 0], unit[used, 1] = np.float32(x / norm), np.float32(y / norm)
            unit[used, 2] = np.float32(z / norm)
            counts[used] = np.int64(np.floor(length / step))
            ends[used] = np.int64(np.floor(np.float64(points[p, 2]) / voxel))
            used += 1
    return unit[:used], counts[:used], ends[:used]


@kernel
def _floor(x):
    """floor of a float32 as int64 (exact below 2**24: voxel coordinates are below 2**20),
    without libm's floorf call: truncate, then step down below zero."""
    i = np.int64(x)
    return i - 1 if x < np.float32(i) else i


@kernel
def _mark(
    origin,
    unit,
    counts,
    ends,
    margin,
    step,
    state,
    bits,
    dense,
    low,
    padded,
    grid,
    block_keys,
    count,
):
    block_voxels = 1 << (3 * bits)
    local = (1 << bits) - 1
    ox, oy, oz = origin[0], origin[1], origin[2]
    half = np.float32(0.5)
    for ray in range(len(counts)):
        dx, dy, dz = unit[ray, 0], unit[ray, 1], unit[ray, 2]
        floor = ends[ray] + margin  # ground voxels at this z or higher: clearly above the end
        bi, bj, bk, number = 0, 0, 0, -1  # no block yet
        for sample in range(counts[ray]):
            t = (np.float32(sample) + half) * step
            i, j, k = _floor(ox + dx * t), _floor(oy + dy * t), _floor(oz + dz * t)
            if number < 0 or (i >> bits) != bi or (j >> bits) != bj or (k >> bits) != bk:
                bi, bj, bk = i >> bits, j >> bits, k >> bits
                number = block_number(bi, bj, bk, dense, low, padded, grid, block_keys, count)
            slot = number * block_voxels + (
                ((i & local) << (2 * bits)) | ((j & local) << bits) | (k & local)
            )
            value = state[slot]
            # TRACKED (1) -> SEEN (3); 0 stays 0; a ground voxel only when the ray ends
            # clearly below it (no branch: see the module's note)
            allowed = 1 - ((value >> 3) & 1) * (1 - (k >= floor))
            state[slot] = value | (((value & TRACKED) * allowed) << 1)
