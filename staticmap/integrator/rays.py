"""Free-space samples along the rays of one scan, as DUFOMap marks misses.

A ray runs from the sensor origin to its hit. Its last ``sensor_noise`` metres are left out
(range noise must not free the surface the ray hit) and it is cut at ``free_space_range``.
Samples are spaced ``ray_step`` voxels apart. Work is in voxel units, float32, per axis.
"""

from __future__ import annotations

from typing import Iterator

import numpy as np

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.keys import pack_axes


def free_space_keys(origin: np.ndarray, points: np.ndarray, config: IntegratorConfig
                    ) -> Iterator[np.ndarray]:
    """Voxel keys of the free-space samples of a scan's rays, in chunks (keys repeat)."""
    voxel = config.voxel_size
    origin = np.asarray(origin, dtype=np.float64).reshape(3)
    rays = (np.asarray(points, dtype=np.float64)[:: config.ray_stride] - origin) / voxel
    ranges = np.linalg.norm(rays, axis=1)
    lengths = np.minimum(ranges - config.sensor_noise / voxel, config.free_space_range / voxel)
    step = config.ray_step
    usable = lengths > step
    directions = (rays[usable] / ranges[usable, None]).astype(np.float32)
    counts = np.floor(lengths[usable] / step).astype(np.int64)
    ends = np.cumsum(counts)
    origin_voxels = (origin / voxel).astype(np.float32)
    start = 0
    while start < len(counts):
        # Rays [start, stop) hold at most chunk_samples samples (at least one ray).
        base = ends[start - 1] if start else 0
        stop = max(start + 1, int(np.searchsorted(ends, base + config.chunk_samples, "right")))
        chunk = counts[start:stop]
        ray = np.repeat(np.arange(start, stop, dtype=np.int32), chunk)
        first = np.repeat((np.cumsum(chunk) - chunk).astype(np.float32), chunk)
        t = (np.arange(len(ray), dtype=np.float32) - first + np.float32(0.5)) * np.float32(step)
        axes = [np.floor(origin_voxels[a] + directions[ray, a] * t).astype(np.int64)
                for a in range(3)]
        yield pack_axes(*axes)
        start = stop
