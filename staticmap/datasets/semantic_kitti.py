"""Reader of the SemanticKITTI / KITTI odometry layout of one sequence.

``velodyne/NNNNNN.bin`` scans, optional ``labels/NNNNNN.label``, optional ``poses.txt``
(camera poses, turned into LiDAR poses with ``Tr`` from ``calib.txt``: T_lidar = inv(Tr) @ P @ Tr)
and optional ``times.txt``.
"""

from __future__ import annotations

import logging
import os
import stat
from pathlib import Path

import numpy as np

from mambamos.files.reading import file_kind
from staticmap.datasets.base import (
    ScanSequence,
    check_count,
    drop_non_finite,
    read_optional_times,
    scan_files,
)
from staticmap.errors import DataError
from staticmap.io import kitti
from staticmap.scan import Scan

log = logging.getLogger(__name__)


def camera_to_lidar_poses(camera_poses: np.ndarray, tr: np.ndarray) -> np.ndarray:
    """KITTI camera poses to LiDAR poses; ``tr`` maps LiDAR to camera coordinates."""
    return np.linalg.inv(tr) @ camera_poses @ tr


def lidar_to_camera_poses(lidar_poses: np.ndarray, tr: np.ndarray) -> np.ndarray:
    return tr @ lidar_poses @ np.linalg.inv(tr)


class SemanticKittiSequence(ScanSequence):
    """One sequence folder (``.../sequences/08``) holding ``velodyne/`` and maybe more."""

    format = "semantic-kitti"

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.files = scan_files(self.path / "velodyne", ".bin")
        if not self.files:
            raise DataError(self.path / "velodyne", "no scans found (expected NNNNNN.bin files)")
        n = len(self.files)
        self.label_files = self._find_labels(n)
        self.calib_tr = self._read_tr()
        self.poses = self._read_poses(n)
        self.timestamps = read_optional_times(self.path, n)

    def _find_labels(self, n: int) -> list[Path | None] | None:
        """Label file of every scan, None where a scan has none (labels on some frames only
        are accepted: scoring uses the labelled frames); None when no scan has one."""
        folder = self.path / "labels"
        if not folder.is_dir():
            return None
        files = [folder / f"{scan.stem}.label" for scan in self.files]
        found: list[Path | None] = [f if f.exists() else None for f in files]
        for frame, label_file in enumerate(found):
            if label_file is not None:
                _check_label_size(label_file, self.files[frame], frame)
        labelled = sum(f is not None for f in found)
        if labelled == 0:
            return None
        if labelled < n:
            log.info(
                "%s: %d of %d scans have labels; the others are read without", folder, labelled, n
            )
        return found

    def _read_tr(self) -> np.ndarray:
        calib = self.path / "calib.txt"
        if calib.exists():
            return kitti.read_calib_tr(calib)
        if (self.path / "poses.txt").exists():
            log.warning(
                "%s: no calib.txt; taking poses.txt as LiDAR poses (Tr = identity)", self.path
            )
        return np.eye(4)

    def _read_poses(self, n: int) -> np.ndarray | None:
        poses_path = self.path / "poses.txt"
        if not poses_path.exists():
            return None
        camera_poses = check_count(poses_path, kitti.read_kitti_poses(poses_path), n, "poses")
        return camera_to_lidar_poses(camera_poses, self.calib_tr)

    def __len__(self) -> int:
        return len(self.files)

    @property
    def has_labels(self) -> bool:
        """True when at least one scan has labels (see ``labelled_frames``)."""
        return self.label_files is not None

    @property
    def labelled_frames(self) -> list[int]:
        """Indices of the scans that have a label file."""
        if self.label_files is None:
            return []
        return [k for k, f in enumerate(self.label_files) if f is not None]

    def _read(self, index: int) -> Scan:
        path = self.files[index]
        points, remission = kitti.read_bin(path, frame=index)
        labels = None
        label_file = None if self.label_files is None else self.label_files[index]
        if label_file is not None:
            labels = kitti.read_label(label_file, frame=index, expected=len(points))
        scan = Scan(
            points=points,
            index=index,
            timestamp=float(self.timestamps[index]),
            intensity=remission,
            labels=labels,
            pose=None if self.poses is None else self.poses[index],
            source=path,
        )
        return drop_non_finite(scan)


def _check_label_size(label_file: Path, scan_file: Path, frame: int) -> None:
    """A label file must be a regular file of 4 bytes per point of its scan: checked when the
    sequence opens, so a device or a wrong file fails before any work, not mid-build."""
    status = os.stat(label_file)
    if not stat.S_ISREG(status.st_mode):
        raise DataError(
            label_file,
            f"not a regular file ({file_kind(status.st_mode)}): cannot read labels from it",
            frame,
        )
    scan_bytes = os.stat(scan_file).st_size
    if scan_bytes % kitti.BIN_RECORD_BYTES:
        return  # a damaged scan: its own read says so, naming it
    points = scan_bytes // kitti.BIN_RECORD_BYTES
    if status.st_size != 4 * points:
        raise DataError(
            label_file,
            f"{status.st_size / 4:g} labels for a scan of {points} "
            f"points ({status.st_size:,} bytes, not {4 * points:,})",
            frame,
        )
