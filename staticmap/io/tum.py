"""TUM trajectory files (``t tx ty tz qx qy qz qw``), the one TUM writer of both stages.

KITTI pose files are read and written by ``staticmap.io.kitti``.
"""

from __future__ import annotations

import io
import logging
from pathlib import Path

import numpy as np

from mambamos.files.atomic import write_text
from mambamos.files.reading import read_text
from staticmap.errors import DataError
from staticmap.io.quaternions import matrix_to_quaternion, quaternion_to_matrix

log = logging.getLogger(__name__)


def tum_timestamps(timestamps: np.ndarray, rate_hz: float = 10.0) -> np.ndarray:
    """Timestamps usable in a TUM file: the given ones when they strictly increase, else
    frame index / ``rate_hz`` (evo associates poses by time, so duplicates would break it)."""
    timestamps = np.asarray(timestamps, dtype=np.float64)
    if len(timestamps) < 2 or (np.isfinite(timestamps).all() and np.all(np.diff(timestamps) > 0)):
        return timestamps
    log.warning(
        "scan timestamps do not strictly increase: the TUM file uses index / %g Hz", rate_hz
    )
    return np.arange(len(timestamps)) / rate_hz


def write_tum_poses(path: str | Path, timestamps: np.ndarray, poses: np.ndarray) -> None:
    """Write (N,4,4) poses with their (N,) timestamps in the TUM trajectory format."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    stamps = tum_timestamps(timestamps)
    if len(stamps) != len(poses):
        raise ValueError(f"{len(stamps)} timestamps for {len(poses)} poses")
    quaternions = matrix_to_quaternion(poses[:, :3, :3])  # x, y, z, w
    lines = [
        " ".join(f"{v:.9f}" for v in (t, *pose[:3, 3], *q))
        for t, pose, q in zip(stamps, poses, quaternions)
    ]
    write_text(path, "".join(line + "\n" for line in lines))


def read_tum_poses(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Timestamps (N,) and poses (N,4,4) of a TUM trajectory file."""
    text = read_text(path, "poses")
    try:
        rows = np.loadtxt(io.StringIO(text), ndmin=2)
    except ValueError as error:
        raise DataError(path, f"not a TUM trajectory (t x y z qx qy qz qw rows): {error}") from None
    if rows.size and (rows.shape[1] != 8 or not np.isfinite(rows).all()):
        raise DataError(path, f"expected 8 finite numbers a row, got {rows.shape[1]}")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :3] = quaternion_to_matrix(rows[:, 4:8])
    poses[:, :3, 3] = rows[:, 1:4]
    return rows[:, 0], poses
