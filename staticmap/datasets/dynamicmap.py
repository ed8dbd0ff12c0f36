"""Reader of the DynamicMap-benchmark layout (KTH-RPL/DynamicMap_Benchmark).

``pcd/NNNNNN.pcd`` frames hold WORLD-frame points with the sensor pose in the VIEWPOINT header
(``tx ty tz qw qx qy qz``); ``gt_cloud.pcd`` is every frame concatenated with ``intensity``
1 for dynamic and 0 for static points. The per-frame ``intensity`` column holds those 0/1
labels rather than LiDAR intensity, so this reader never extracts it: scans come back in the
sensor frame (inverse pose applied) with intensity and labels None, and the ground truth is
available only as a map, through ``ground_truth_map()``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.files.reading import open_regular
from staticmap.datasets.base import ScanSequence, default_timestamps, drop_non_finite, scan_files
from staticmap.errors import DataError
from staticmap.io.pcd import read_pcd
from staticmap.io.pcd_header import parse_header
from staticmap.io.quaternions import matrix_to_quaternion, quaternion_to_matrix
from staticmap.scan import Scan

GT_CLOUD = "gt_cloud.pcd"
HEADER_BYTES = 4096


def viewpoint_to_pose(viewpoint: np.ndarray) -> np.ndarray:
    """A PCD VIEWPOINT ``tx ty tz qw qx qy qz`` as a 4x4 sensor-to-world pose."""
    tx, ty, tz, qw, qx, qy, qz = np.asarray(viewpoint, dtype=np.float64).reshape(7)
    pose = np.eye(4)
    pose[:3, :3] = quaternion_to_matrix(np.array([qx, qy, qz, qw]))
    pose[:3, 3] = [tx, ty, tz]
    return pose


def pose_to_viewpoint(pose: np.ndarray) -> np.ndarray:
    pose = np.asarray(pose, dtype=np.float64).reshape(4, 4)
    qx, qy, qz, qw = matrix_to_quaternion(pose[:3, :3])
    return np.array([*pose[:3, 3], qw, qx, qy, qz])


class DynamicMapSequence(ScanSequence):
    format = "dynamicmap"

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.files = scan_files(self.path / "pcd", ".pcd")
        if not self.files:
            raise DataError(self.path / "pcd", "no scans found (expected NNNNNN.pcd frames)")
        self.poses = np.stack([self._header_pose(i, f) for i, f in enumerate(self.files)])
        self.timestamps = default_timestamps(len(self.files))

    def _header_pose(self, index: int, path: Path) -> np.ndarray:
        with open_regular(path, "PCD", index) as (handle, _size):
            try:
                head = handle.read(HEADER_BYTES)
                if b"DATA" not in head:  # an unusually long header: read on
                    head += handle.read()
            except OSError as error:
                raise DataError(path, f"cannot read PCD ({error.strerror})", index) from error
        header, _ = parse_header(path, head, index)
        if not np.isfinite(header.viewpoint).all():
            values = " ".join(f"{v:g}" for v in header.viewpoint)
            raise DataError(path, f"VIEWPOINT has NaN/inf values ({values})", index)
        try:
            return viewpoint_to_pose(header.viewpoint)
        except ValueError as error:
            raise DataError(path, f"VIEWPOINT is not a pose ({error})", index) from None

    def __len__(self) -> int:
        return len(self.files)

    @property
    def has_ground_truth(self) -> bool:
        return (self.path / GT_CLOUD).exists()

    def _read(self, index: int) -> Scan:
        path = self.files[index]
        columns, _viewpoint = read_pcd(path, frame=index, fields=("x", "y", "z"))
        world = np.stack([columns[a] for a in "xyz"], axis=1).astype(np.float64)
        pose = self.poses[index]
        sensor = (world - pose[:3, 3]) @ pose[:3, :3]  # inverse pose: R^T (p - t)
        scan = Scan(
            points=sensor,
            index=index,
            timestamp=float(self.timestamps[index]),
            pose=pose,
            source=path,
        )
        return drop_non_finite(scan)

    def ground_truth_map(self) -> tuple[np.ndarray, np.ndarray]:
        """The labelled map: world-frame points (M, 3) float32 and dynamic flags (M,) bool."""
        path = self.path / GT_CLOUD
        if not path.exists():
            raise DataError(path, "no ground-truth map in this DynamicMap sequence")
        columns, _ = read_pcd(path, fields=("x", "y", "z", "intensity"))
        points = np.stack([columns[a] for a in "xyz"], axis=1).astype(np.float32)
        return points, columns["intensity"] > 0.5
