"""How well a scan fits at its pose, measured from the registration's own residuals.

Each scan's registration points (kiss-icp's ``source``) are matched point-to-plane
(``staticmap.poses.planes``) against the map built so far: the last few scans' points at their
poses (the odometry's or the given ones, so ``--poses ground-truth`` is checked the same way).
Per scan:

- ``matched``: share of the points with a planar neighbourhood within ``max_distance``;
- ``inliers``: share of the matched points within ``inlier_distance`` of their plane;
- ``rmse``: point-to-plane rmse of the inliers, metres;
- ``weakest`` and ``condition``: the smallest eigenvalue, and largest over smallest, of the 6x6
  information ``J^T J / M`` of the inliers, with ``J = (n, (p - o) x n / L)`` (``o`` the sensor,
  ``L`` the inliers' median range, so rotations count as displacements at that range). The
  translation block has trace 1, so ``weakest`` is at most about 1/3; it is 0.09-0.14 on the
  demo drive's streets, about 1e-4 in a featureless corridor and 0 on a plane.
- ``sigma``: ``rmse / sqrt(weakest * M)``, metres: the standard deviation, in the weakest
  direction, of a least-squares pose from these residuals (independent errors assumed, so a
  lower bound; it grows with the residuals and with degeneracy).

(A point-to-point system's ``J^T J`` depends on the points only, not on the surfaces they lie
on: it cannot see a corridor, so the planes' normals carry the conditioning here.)
"""

from __future__ import annotations

from collections import deque
from dataclasses import asdict, dataclass

import numpy as np

from staticmap.poses.plane_icp import plane_jacobian
from staticmap.poses.planes import PlaneReference


@dataclass
class ScanQuality:
    """The fit of one scan at its pose (see the module's text); NaN where nothing matched."""

    matched: float = float("nan")
    inliers: float = float("nan")
    rmse: float = float("nan")
    weakest: float = float("nan")
    condition: float = float("nan")
    sigma: float = float("nan")

    def as_dict(self) -> dict[str, float | None]:
        return {k: (round(v, 6) if np.isfinite(v) else None) for k, v in asdict(self).items()}


def measure_fit(
    source: np.ndarray,
    pose: np.ndarray,
    reference: PlaneReference,
    max_distance: float,
    inlier_distance: float,
) -> ScanQuality:
    """The quality of ``source`` (sensor frame) at ``pose`` against ``reference``."""
    if len(source) == 0:
        return ScanQuality()
    matches = reference.match(source, pose, max_distance)
    quality = ScanQuality(matched=float(np.mean(matches.matched)))
    if len(matches.points) == 0:
        return quality
    residuals = matches.residuals
    inlier = np.abs(residuals) < inlier_distance
    quality.inliers = float(np.mean(inlier))
    count = int(inlier.sum())
    if count < 6:
        return quality
    quality.rmse = float(np.sqrt(np.mean(residuals[inlier] ** 2)))
    offsets = matches.points[inlier] - pose[:3, 3]
    length = max(float(np.median(np.linalg.norm(offsets, axis=1))), 1e-6)
    normals = matches.normals[inlier]
    jacobian = plane_jacobian(offsets, normals)  # rotation about the sensor, per lever metre
    jacobian[:, 3:] /= length
    eigenvalues = np.linalg.eigvalsh(jacobian.T @ jacobian / count)
    quality.weakest = float(max(eigenvalues[0], 0.0))
    quality.condition = float(eigenvalues[-1] / max(eigenvalues[0], 1e-12))
    quality.sigma = float(quality.rmse / np.sqrt(max(quality.weakest * count, 1e-12)))
    return quality


class FitMeter:
    """The map built so far (the last ``scans`` scans at their poses) and each scan's fit to it."""

    def __init__(self, voxel_size: float, scans: int = 3, inlier_share: float = 0.1):
        self.max_distance = float(voxel_size)
        self.inlier_distance = inlier_share * float(voxel_size)
        self._recent: deque[np.ndarray] = deque(maxlen=scans)

    def measure(self, source: np.ndarray, pose: np.ndarray) -> ScanQuality:
        """The fit of ``source`` (sensor frame) at ``pose``; empty before the first scan."""
        if not self._recent:
            return ScanQuality()
        reference = PlaneReference(np.concatenate(list(self._recent)))
        return measure_fit(source, pose, reference, self.max_distance, self.inlier_distance)

    def remember(self, points: np.ndarray, pose: np.ndarray) -> None:
        """Add a scan's (downsampled, sensor-frame) points at its pose to the map."""
        points = np.asarray(points, np.float64)
        self._recent.append(points @ pose[:3, :3].T + pose[:3, 3])
