"""The map's local frame: the input frame shifted by an origin, so that coordinates stay small.

GNSS/INS poses sit at UTM scale (x ~500 km, y ~5,400 km): float32 points there are ~0.5 m
apart and the voxel grid (21-bit coordinates) cannot hold them. The build subtracts an origin
from the poses before any world point is made, writes the maps and poses in that local frame,
and records the origin (report.json ``map_origin``, the PLY header ``comment origin``).
"""

from __future__ import annotations

import numpy as np

from staticmap.errors import DataError
from staticmap.integrator.keys import COORDINATE_LIMIT

# Beyond 10 km float32 steps exceed 1 mm; closer drives keep the input frame (origin 0).
LOCAL_BEYOND_M = 10_000.0


def local_origin(poses: np.ndarray) -> np.ndarray:
    """(3,) origin: the first position (whole metres) if the drive goes beyond 10 km, else 0."""
    positions = np.asarray(poses, np.float64)[:, :3, 3]
    if len(positions) == 0 or np.abs(positions).max() <= LOCAL_BEYOND_M:
        return np.zeros(3)
    return np.round(positions[0])


def shifted(poses: np.ndarray, origin: np.ndarray) -> np.ndarray:
    """The poses with ``origin`` subtracted from their translations (a copy)."""
    local = np.array(poses, dtype=np.float64, copy=True)
    local[:, :3, 3] -= origin
    return local


def check_in_grid(world_points: np.ndarray, voxel_size: float, path, frame: int) -> None:
    """DataError naming the frame and the setting when points fall outside the voxel grid."""
    if len(world_points) == 0:
        return
    reach = float(np.abs(world_points).max())
    half = COORDINATE_LIMIT * voxel_size
    if not reach < half:
        raise DataError(
            path,
            f"points {reach:,.0f} m from the map origin, beyond the voxel "
            f"grid (+-{half:,.1f} m at integrator.voxel_size {voxel_size:g} m): "
            "raise integrator.voxel_size",
            frame,
        )


def origin_comments(origin: np.ndarray) -> list[str]:
    """PLY header lines that say the map's frame."""
    x, y, z = (f"{v:.3f}" for v in origin)
    return [f"origin {x} {y} {z}", "frame local: input frame minus origin"]


def read_origin(comments: list[str]) -> np.ndarray:
    """The origin of a map from its PLY comments (0 for maps without one)."""
    for comment in comments:
        words = comment.split()
        if len(words) == 4 and words[0] == "origin":
            return np.array([float(v) for v in words[1:]])
    return np.zeros(3)
