"""Readers of KITTI raw drives (``<date>/<drive>_sync/``) and what KITTI-360 shares with them.

A drive holds ``velodyne_points/data/NNNNNNNNNN.bin`` (float32 x, y, z, reflectance) and
``velodyne_points/timestamps.txt`` (``2011-09-26 13:02:25.964389445`` per scan). KITTI raw
poses come from ``oxts/data/*.txt`` (GPS/IMU) as the KITTI devkit computes them (Mercator
projection at the first latitude, roll-pitch-yaw), moved to the LiDAR with
``../calib_imu_to_velo.txt`` and expressed relative to the first scan.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from mambamos.files.reading import read_text
from staticmap.datasets.base import (
    ScanSequence,
    check_count,
    default_timestamps,
    drop_non_finite,
    scan_files,
)
from staticmap.errors import DataError
from staticmap.io import kitti
from staticmap.scan import Scan

log = logging.getLogger(__name__)
EARTH_RADIUS_M = 6378137.0  # the devkit's convertOxtsToPose


def read_kitti_timestamps(path: Path) -> np.ndarray:
    """``YYYY-MM-DD HH:MM:SS.fffffffff`` lines as seconds since the epoch, (N,) float64."""
    stamps = []
    for line_number, line in enumerate(read_text(path, "timestamps").splitlines()):
        if not line.strip():
            continue
        try:
            stamp = np.datetime64(line.strip().replace(" ", "T"), "ns")
        except ValueError:
            raise DataError(
                path,
                f"line {line_number + 1}: {line.strip()!r} is not a "
                "timestamp like 2011-09-26 13:02:25.964389445",
                len(stamps),
            ) from None
        stamps.append(stamp.astype(np.int64))
    return np.asarray(stamps, dtype=np.int64) * 1e-9


def oxts_to_poses(oxts: np.ndarray) -> np.ndarray:
    """(N, 4, 4) IMU-to-world poses of OXTS rows (lat, lon, alt, roll, pitch, yaw, ...)."""
    from scipy.spatial.transform import Rotation

    lat, lon, alt = oxts[:, 0], oxts[:, 1], oxts[:, 2]
    scale = np.cos(np.deg2rad(lat[0]))
    poses = np.tile(np.eye(4), (len(oxts), 1, 1))
    poses[:, 0, 3] = scale * np.deg2rad(lon) * EARTH_RADIUS_M
    poses[:, 1, 3] = scale * EARTH_RADIUS_M * np.log(np.tan(np.deg2rad(90.0 + lat) / 2.0))
    poses[:, 2, 3] = alt
    # R = Rz(yaw) Ry(pitch) Rx(roll): intrinsic z-y-x.
    poses[:, :3, :3] = Rotation.from_euler("ZYX", oxts[:, [5, 4, 3]]).as_matrix()
    return poses


def read_rigid(path: Path) -> np.ndarray:
    """A KITTI calib file with ``R:`` (9 numbers) and ``T:`` (3) rows as a 4x4 transform."""
    values = {}
    for line in read_text(path, "calibration").splitlines():
        key, _, rest = line.partition(":")
        values[key.strip()] = rest.split()
    try:
        transform = np.eye(4)
        transform[:3, :3] = np.asarray(values["R"], float).reshape(3, 3)
        transform[:3, 3] = np.asarray(values["T"], float).reshape(3)
    except (KeyError, ValueError):
        raise DataError(path, "expected rows 'R: 9 numbers' and 'T: 3 numbers'") from None
    return transform


class VelodyneDrive(ScanSequence):
    """Scans and timestamps of a ``velodyne_points`` folder; subclasses add the poses."""

    format = "kitti-raw"

    def __init__(self, path: str | Path):
        self.path = Path(path)
        folder = self.path / "velodyne_points"
        self.files = scan_files(folder / "data", ".bin")
        if not self.files:
            raise DataError(folder / "data", "no scans found (expected NNNNNNNNNN.bin files)")
        stamps = folder / "timestamps.txt"
        self.timestamps = default_timestamps(len(self.files))
        if stamps.exists():
            self.timestamps = check_count(
                stamps, read_kitti_timestamps(stamps), len(self.files), "timestamps"
            )
        self.poses = None

    def __len__(self) -> int:
        return len(self.files)

    def _read(self, index: int) -> Scan:
        path = self.files[index]
        points, remission = kitti.read_bin(path, frame=index)
        scan = Scan(
            points=points,
            index=index,
            timestamp=float(self.timestamps[index]),
            intensity=remission,
            pose=None if self.poses is None else self.poses[index],
            source=path,
        )
        return drop_non_finite(scan)


class KittiRawDrive(VelodyneDrive):
    """A KITTI raw drive folder, with LiDAR poses from its OXTS data when present."""

    def __init__(self, path: str | Path):
        super().__init__(path)
        oxts_files = scan_files(self.path / "oxts" / "data", ".txt")
        if oxts_files:
            self.poses = self._oxts_poses(oxts_files)

    def _oxts_poses(self, files: list[Path]) -> np.ndarray:
        rows = []
        for frame, path in enumerate(files[: len(self.files)]):
            try:
                rows.append(
                    np.asarray(read_text(path, "poses", frame).split()[:6], dtype=np.float64)
                )
            except ValueError:
                raise DataError(
                    path, "expected OXTS numbers (lat lon alt roll pitch yaw ...)", frame
                ) from None
            if len(rows[-1]) < 6:
                raise DataError(path, "fewer than 6 OXTS numbers", frame)
        oxts = check_count(
            self.path / "oxts" / "data", np.stack(rows), len(self.files), "OXTS files"
        )
        calib = self.path.parent / "calib_imu_to_velo.txt"
        imu_to_velo = np.eye(4)
        if calib.exists():
            imu_to_velo = read_rigid(calib)
        else:
            log.warning("%s: no %s; taking the IMU poses as LiDAR poses", self.path, calib.name)
        lidar = oxts_to_poses(oxts) @ np.linalg.inv(imu_to_velo)
        return np.linalg.inv(lidar[0]) @ lidar  # relative to the first scan
