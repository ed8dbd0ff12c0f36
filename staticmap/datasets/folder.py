"""Reader of a folder of per-scan files (.bin, .ply, .pcd or .npy) sorted by name.

Points are in the sensor frame. An optional ``poses.txt`` beside the scans (KITTI rows, sensor
to world, one per scan) gives the poses and an optional ``times.txt`` the timestamps.
PLY and PCD scans may carry ``intensity`` (or ``remission``/``reflectance``), ``label``
(uint32 SemanticKITTI) and ``time`` (float seconds relative to the scan) columns. ``.npy``
holds an (N, 3) or (N, 4) array, the fourth column being intensity.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.datasets.base import (
    ScanSequence,
    check_count,
    drop_non_finite,
    read_optional_times,
    scan_files,
)
from staticmap.errors import DataError
from staticmap.io import kitti
from staticmap.io.pcd import read_pcd
from staticmap.io.ply import read_ply
from staticmap.scan import Scan

SCAN_SUFFIXES = (".bin", ".ply", ".pcd", ".npy")
INTENSITY_NAMES = ("intensity", "remission", "reflectance")


def columns_to_fields(path: Path, columns: dict[str, np.ndarray], frame: int) -> dict:
    """Scan fields from named columns (PLY vertex properties, PCD fields)."""
    missing = [axis for axis in "xyz" if axis not in columns]
    if missing:
        raise DataError(path, f"no {'/'.join(missing)} field (found: {', '.join(columns)})", frame)
    fields = {"points": np.stack([columns[a].reshape(-1) for a in "xyz"], axis=1)}
    intensity = next((columns[n] for n in INTENSITY_NAMES if n in columns), None)
    fields["intensity"] = None if intensity is None else intensity.reshape(-1)
    label = columns.get("label")
    fields["labels"] = None if label is None else label.reshape(-1).astype(np.uint32)
    fields["times"] = None if "time" not in columns else columns["time"].reshape(-1)
    return fields


def read_npy(path: Path, frame: int) -> dict:
    try:
        array = np.load(path, allow_pickle=False)
    except (OSError, ValueError) as error:
        raise DataError(path, f"cannot read .npy scan ({error})", frame) from None
    if array.ndim != 2 or array.shape[1] not in (3, 4) or array.dtype.kind not in "fiu":
        raise DataError(
            path,
            f"expected an (N, 3) or (N, 4) numeric array, got {array.shape} {array.dtype}",
            frame,
        )
    return {"points": array[:, :3], "intensity": array[:, 3] if array.shape[1] == 4 else None}


class ScanFolder(ScanSequence):
    def __init__(self, path: str | Path, suffix: str):
        if suffix not in SCAN_SUFFIXES:
            raise ValueError(f"scan suffix {suffix!r} is not one of {SCAN_SUFFIXES}")
        self.path = Path(path)
        self.suffix = suffix
        self.format = f"{suffix[1:]}-folder"
        self.files = scan_files(self.path, suffix)
        if not self.files:
            raise DataError(self.path, f"no scans found (expected *{suffix} files)")
        n = len(self.files)
        poses_path = self.path / "poses.txt"
        self.poses = None
        if poses_path.exists():
            self.poses = check_count(poses_path, kitti.read_kitti_poses(poses_path), n, "poses")
        self.timestamps = read_optional_times(self.path, n)
        self._has_labels: bool | None = None

    def __len__(self) -> int:
        return len(self.files)

    @property
    def has_labels(self) -> bool:
        """Whether the scans carry a ``label`` column (looked up in the first scan)."""
        if self._has_labels is None:
            self._has_labels = self.suffix in (".ply", ".pcd") and self._read(0).labels is not None
        return self._has_labels

    def _fields(self, path: Path, index: int) -> dict:
        if self.suffix == ".bin":
            points, remission = kitti.read_bin(path, frame=index)
            return {"points": points, "intensity": remission}
        if self.suffix == ".npy":
            return read_npy(path, index)
        if self.suffix == ".ply":
            return columns_to_fields(path, read_ply(path, frame=index), index)
        columns, _viewpoint = read_pcd(path, frame=index)
        return columns_to_fields(path, columns, index)

    def _read(self, index: int) -> Scan:
        path = self.files[index]
        scan = Scan(
            index=index,
            timestamp=float(self.timestamps[index]),
            pose=None if self.poses is None else self.poses[index],
            source=path,
            **self._fields(path, index),
        )
        return drop_non_finite(scan)
