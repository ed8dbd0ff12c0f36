"""Raw sweeps: every column fired from the sensor pose at its own time.

The sensor spins clockwise seen from above (as Velodyne and Ouster sensors do), starting and
ending behind the car, and the sweep ends at the frame time: column times run from -1/rate to
0 s relative to the scan's timestamp, and the scan's pose is the pose at the end. Points stay
in the sensor frame at their own column time (not deskewed, like KITTI's raw velodyne and any
unrectified driver output), so deskewing them with the motion over the sweep (kiss-icp takes
the latest point time as the reference) gives the scan in the frame of its pose.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation, Slerp

KNOTS = 5  # poses sampled over a sweep; between them the pose is interpolated
AGENT_SLICES = 10  # agents are placed at the time of each tenth of the sweep


def column_times(columns: int, phase: float, period: float) -> np.ndarray:
    """Time of each column relative to the end of the sweep, in [-period, 0)."""
    azimuth = phase + np.arange(columns) * 2 * np.pi / columns
    fraction = np.mod(np.pi - azimuth, 2 * np.pi) / (2 * np.pi)  # clockwise from the back
    return (fraction - 1.0) * period


def column_poses(
    pose_at, t: float, times: np.ndarray, period: float
) -> tuple[np.ndarray, np.ndarray]:
    """(rotations (C, 3, 3), origins (C, 3)) of the sensor at ``t + times``, interpolated
    between KNOTS poses ``pose_at(time)`` over the sweep."""
    knot_times = t + np.linspace(-period, 0.0, KNOTS)
    knots = np.stack([pose_at(max(float(k), 0.0)) for k in knot_times])
    query = np.clip(t + times, knot_times[0], knot_times[-1])
    rotations = Slerp(knot_times, Rotation.from_matrix(knots[:, :3, :3]))(query).as_matrix()
    origins = np.stack([np.interp(query, knot_times, knots[:, i, 3]) for i in range(3)], 1)
    return rotations, origins


def agent_slices(times: np.ndarray, beams: int, period: float) -> list[tuple[np.ndarray, float]]:
    """(ray indices, slice mid time) for AGENT_SLICES equal parts of the sweep."""
    edges = np.linspace(-period, 0.0, AGENT_SLICES + 1)
    part = np.clip(np.searchsorted(edges, times, side="right") - 1, 0, AGENT_SLICES - 1)
    ray_part = np.repeat(part, beams)
    return [
        (np.flatnonzero(ray_part == k), float((edges[k] + edges[k + 1]) / 2))
        for k in range(AGENT_SLICES)
        if np.any(part == k)
    ]
