"""Free-space samples along the rays of one scan, as DUFOMap marks misses.

A ray runs from the sensor origin to its hit. Its last ``sensor_noise`` metres are left out
(range noise must not free the surface the ray hit) and it is cut at ``free_space_range``.
Samples are spaced ``ray_step`` voxels apart. Work is in voxel units, float32, per axis.

Most samples lie in empty air, far from any tracked voxel. Given a ``BlockSet`` of the tracked
voxels, a ray is cut into segments of samples spanning less than a block, and only segments
whose bounding box touches a block holding a tracked voxel are sampled. This drops no sample
that could be tracked: a sample's coordinate, rounded in float32, is monotone along the ray
(every rounding step is monotone), so the voxels of a segment's samples lie in the box of its
first and last sample, which are computed exactly as the samples are.
"""

from __future__ import annotations

from typing import Iterator

import numpy as np

from staticmap.integrator.blocks import BlockSet
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.keys import Axes


def _voxels(origin: np.ndarray, directions: list[np.ndarray], ray: np.ndarray,
            sample: np.ndarray, step: float) -> Axes:
    """int32 voxel coordinates of sample ``sample`` (index along its ray) of ray ``ray``."""
    t = (sample.astype(np.float32) + np.float32(0.5)) * np.float32(step)
    return tuple(np.floor(origin[a] + directions[a][ray] * t).astype(np.int32) for a in range(3))


def _within(lengths: np.ndarray) -> np.ndarray:
    """0, 1, ..., n - 1 for each n of ``lengths``, concatenated."""
    total = int(lengths.sum())
    return np.arange(total, dtype=np.int64) - np.repeat(np.cumsum(lengths) - lengths, lengths)


def free_space_voxels(origin: np.ndarray, points: np.ndarray, config: IntegratorConfig,
                      blocks: BlockSet | None = None) -> Iterator[Axes]:
    """Per-axis int32 voxel coordinates of a scan's free-space samples, in chunks (voxels
    repeat); with ``blocks``, only the samples of segments that touch its non-empty blocks."""
    voxel = config.voxel_size
    origin = np.asarray(origin, dtype=np.float64).reshape(3)
    rays = (np.asarray(points, dtype=np.float64)[:: config.ray_stride] - origin) / voxel
    ranges = np.linalg.norm(rays, axis=1)
    lengths = np.minimum(ranges - config.sensor_noise / voxel, config.free_space_range / voxel)
    step = config.ray_step
    usable = lengths > step
    unit = (rays[usable] / ranges[usable, None]).astype(np.float32)
    directions = [np.ascontiguousarray(unit[:, a]) for a in range(3)]  # 1-D gathers are faster
    counts = np.floor(lengths[usable] / step).astype(np.int64)
    ends = np.cumsum(counts)
    origin_voxels = (origin / voxel).astype(np.float32)
    # Samples per segment: the first and last lie (S - 1) * step < one block apart.
    segment = 1 if blocks is None else int((blocks.size - 1) // step) + 1
    start = 0
    while start < len(counts):
        # Rays [start, stop) hold at most chunk_samples samples (at least one ray).
        base = ends[start - 1] if start else 0
        stop = max(start + 1, int(np.searchsorted(ends, base + config.chunk_samples, "right")))
        rays_here = np.arange(start, stop)
        if blocks is None:
            ray = np.repeat(rays_here, counts[start:stop])
            yield _voxels(origin_voxels, directions, ray, _within(counts[start:stop]), step)
        else:
            per_ray = -(-counts[start:stop] // segment)
            ray = np.repeat(rays_here, per_ray)
            first = _within(per_ray) * segment
            size = np.minimum(segment, counts[ray] - first)
            keep = blocks.touches(_voxels(origin_voxels, directions, ray, first, step),
                                  _voxels(origin_voxels, directions, ray, first + size - 1, step))
            ray, first, size = ray[keep], first[keep], size[keep]
            yield _voxels(origin_voxels, directions, np.repeat(ray, size),
                          np.repeat(first, size) + _within(size), step)
        start = stop
