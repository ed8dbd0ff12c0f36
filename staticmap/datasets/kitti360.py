"""Reader of KITTI-360 drives: ``data_3d_raw/<drive>/velodyne_points/`` scans with poses
from ``data_poses/<drive>/poses.txt``.

poses.txt rows are ``frame r11 ... t3``: the IMU/GPS ("pose") frame to world for the frames
that have a pose (KITTI-360 leaves some out). The LiDAR pose is
``T_world_pose @ T_pose_cam0 @ inv(T_velo_cam0)`` with ``calibration/calib_cam_to_pose.txt``
(``image_00``) and ``calibration/calib_cam_to_velo.txt``, relative to the first scan. Ground
truth poses are given only when every scan has one: a drive with gaps reads without poses
(a warning says which frames have them), and ``staticmap build`` estimates them.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from mambamos.files.reading import read_text
from staticmap.datasets.kitti_raw import VelodyneDrive
from staticmap.errors import DataError

log = logging.getLogger(__name__)


def _matrix(path: Path, numbers: list[str], frame: int | None = None) -> np.ndarray:
    try:
        values = np.asarray(numbers, dtype=np.float64)
    except ValueError:
        raise DataError(path, "expected numbers", frame) from None
    if len(values) not in (12, 16):
        raise DataError(path, f"{len(values)} numbers, expected a 3x4 matrix (12)", frame)
    matrix = np.eye(4)
    matrix[:3, :4] = values[:12].reshape(3, 4)
    return matrix


def read_frame_poses(path: Path) -> dict[int, np.ndarray]:
    """``frame 12 numbers`` rows as {frame: 4x4}."""
    poses = {}
    for line in read_text(path, "poses").splitlines():
        parts = line.split()
        if not parts:
            continue
        if not parts[0].isdigit():
            raise DataError(path, f"row {line[:40]!r} does not start with a frame number")
        poses[int(parts[0])] = _matrix(path, parts[1:], int(parts[0]))
    return poses


def read_lidar_to_pose(calibration: Path) -> np.ndarray:
    """T_pose_velo from calib_cam_to_pose.txt (image_00) and calib_cam_to_velo.txt."""
    cam_to_pose = calibration / "calib_cam_to_pose.txt"
    cam_to_velo = calibration / "calib_cam_to_velo.txt"
    if not (cam_to_pose.exists() and cam_to_velo.exists()):
        log.warning(
            "%s: no calib_cam_to_pose.txt / calib_cam_to_velo.txt; taking the IMU poses "
            "as LiDAR poses",
            calibration,
        )
        return np.eye(4)
    rows = dict(
        line.split(":", 1)
        for line in read_text(cam_to_pose, "calibration").splitlines()
        if ":" in line
    )
    if "image_00" not in rows:
        raise DataError(cam_to_pose, "no image_00 row")
    pose_cam0 = _matrix(cam_to_pose, rows["image_00"].split())
    velo_cam0 = _matrix(cam_to_velo, read_text(cam_to_velo, "calibration").split())
    return pose_cam0 @ np.linalg.inv(velo_cam0)


class Kitti360Drive(VelodyneDrive):
    """One KITTI-360 drive; ``path`` is ``<root>/data_3d_raw/<drive>``."""

    format = "kitti-360"

    def __init__(self, path: str | Path):
        super().__init__(path)
        self.root = self.path.parent.parent
        poses_file = self.root / "data_poses" / self.path.name / "poses.txt"
        if poses_file.exists():
            self.poses = self._lidar_poses(poses_file)

    def _lidar_poses(self, poses_file: Path) -> np.ndarray | None:
        by_frame = read_frame_poses(poses_file)
        frames = [int(f.stem) for f in self.files]
        missing = [f for f in frames if f not in by_frame]
        if missing:
            log.warning(
                "%s: %d of %d scans have a pose (first without: frame %d); reading "
                "without ground-truth poses",
                poses_file,
                len(frames) - len(missing),
                len(frames),
                missing[0],
            )
            return None
        lidar_to_pose = read_lidar_to_pose(self.root / "calibration")
        lidar = np.stack([by_frame[f] for f in frames]) @ lidar_to_pose
        return np.linalg.inv(lidar[0]) @ lidar
