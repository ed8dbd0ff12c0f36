"""The scan data model shared by every stage: one LiDAR sweep and a sequence of them."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterator, Protocol, runtime_checkable

import numpy as np

from staticmap.errors import DataError


def per_input_point(values: np.ndarray, kept: np.ndarray | None, fill=0) -> np.ndarray:
    """Values of the kept points spread over all input points (``fill`` at the dropped ones)."""
    values = np.asarray(values)
    if kept is None:
        return values
    full = np.full((len(kept), *values.shape[1:]), fill, dtype=values.dtype)
    full[kept] = values
    return full


@dataclass
class Scan:
    """One LiDAR sweep in the sensor frame.

    points: (N, 3) float32, metres, sensor frame.
    intensity: (N,) float32 remission in [0, 1], or None.
    times: (N,) float64 per-point time in seconds relative to ``timestamp``, or None.
    labels: (N,) uint32 SemanticKITTI labels (semantic id in the lower 16 bits,
        instance id in the upper 16), or None.
    pose: (4, 4) ground-truth pose, sensor to world, or None.
    kept: (M,) bool over the M points of the source file, true for the N points kept (the
        reader dropped the others: NaN/inf coordinates), or None when every point was kept.
        Per-point outputs use it to keep one entry per point of the input.
    """

    points: np.ndarray
    index: int = 0
    timestamp: float = 0.0
    intensity: np.ndarray | None = None
    times: np.ndarray | None = None
    labels: np.ndarray | None = None
    pose: np.ndarray | None = None
    source: Path | None = field(default=None, compare=False)
    kept: np.ndarray | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        self.points = np.ascontiguousarray(self.points, dtype=np.float32).reshape(-1, 3)
        n = len(self.points)
        for name, dtype in (
            ("intensity", np.float32),
            ("times", np.float64),
            ("labels", np.uint32),
        ):
            value = getattr(self, name)
            if value is None:
                continue
            value = np.ascontiguousarray(value, dtype=dtype).reshape(-1)
            if len(value) != n:
                raise DataError(
                    self.source, f"{name} has {len(value)} entries for {n} points", self.index
                )
            setattr(self, name, value)
        if self.pose is not None:
            self.pose = np.asarray(self.pose, dtype=np.float64).reshape(4, 4)
        if self.kept is not None:
            self.kept = np.asarray(self.kept, dtype=bool).reshape(-1)
            if int(self.kept.sum()) != n:
                raise ValueError(f"kept marks {int(self.kept.sum())} points for {n} points")

    def __len__(self) -> int:
        return len(self.points)

    @property
    def input_points(self) -> int:
        """The number of points of the source file (those the reader dropped included)."""
        return len(self.points) if self.kept is None else len(self.kept)

    def per_input_point(self, values: np.ndarray, fill=0) -> np.ndarray:
        """(N,) values of the kept points -> (M,) values of the input's points, ``fill`` where
        the reader dropped a point: per-point outputs line up with the input file."""
        return per_input_point(values, self.kept, fill)

    def select(self, mask: np.ndarray) -> "Scan":
        """A copy that keeps the points where ``mask`` is true (or the given indices).

        ``kept`` is not carried: a selection is a new point set, not the input file's."""

        def pick(a):
            return None if a is None else a[mask]

        return Scan(
            points=self.points[mask],
            index=self.index,
            timestamp=self.timestamp,
            intensity=pick(self.intensity),
            times=pick(self.times),
            labels=pick(self.labels),
            pose=self.pose,
            source=self.source,
        )

    def world_points(self, pose: np.ndarray | None = None) -> np.ndarray:
        """Points in the world frame with ``pose`` (default: the scan's ground-truth pose)."""
        pose = self.pose if pose is None else pose
        if pose is None:
            raise ValueError(f"scan {self.index} has no pose")
        return (self.points.astype(np.float64) @ pose[:3, :3].T + pose[:3, 3]).astype(np.float32)


@runtime_checkable
class Sequence(Protocol):
    """A sized, indexable iterable of scans with optional ground-truth poses (N, 4, 4)."""

    format: str
    path: Path
    poses: np.ndarray | None

    def __len__(self) -> int: ...

    def __getitem__(self, index: int) -> Scan: ...

    def __iter__(self) -> Iterator[Scan]: ...

    @property
    def has_labels(self) -> bool: ...


def world_scans(
    sequence: Sequence, poses: np.ndarray | None = None, step: int = 1
) -> Iterator[tuple[Scan, np.ndarray]]:
    """(scan, its world points float32) of every ``step``-th scan, read one at a time, with
    ``poses`` (default: each scan's ground-truth pose)."""
    for index in range(0, len(sequence), step):
        scan = sequence[index]
        yield scan, scan.world_points(None if poses is None else poses[index])


# Scan rate assumed when a sequence has no timestamps (KITTI's Velodyne HDL-64 turns at 10 Hz).
DEFAULT_SCAN_PERIOD_S = 0.1


# |R^T R - I| above this is not a rotation: 6-digit KITTI rows are orthonormal to ~1e-6, and a
# scaled or sheared matrix would silently distort every scan put into the map.
ROTATION_TOLERANCE = 1e-3


def check_poses(path: Path | None, poses: np.ndarray, first_frame: int = 0) -> np.ndarray:
    """(N, 4, 4) poses must be finite rigid transforms; DataError naming the frame otherwise."""
    poses = np.asarray(poses, dtype=np.float64)
    finite = np.isfinite(poses).all(axis=(1, 2))
    if not finite.all():
        frame = int(np.argmin(finite))
        raise DataError(path, "the pose has NaN/inf values", first_frame + frame)
    rotations = poses[:, :3, :3]
    error = np.abs(np.swapaxes(rotations, 1, 2) @ rotations - np.eye(3)).max(axis=(1, 2))
    bad = (error > ROTATION_TOLERANCE) | (np.linalg.det(rotations) <= 0)
    if bad.any():
        frame = int(np.argmax(bad))
        raise DataError(
            path,
            f"the pose's 3x3 block is not a rotation (|R^T R - I| = "
            f"{error[frame]:.3g}, det {np.linalg.det(rotations[frame]):.3g})",
            first_frame + frame,
        )
    return poses
