"""Point-to-plane ICP in numpy: Gauss-Newton on ``n . (R p + t - c)`` with Cauchy weights.

The odometry uses it after kiss-icp's point-to-point registration where that one cannot be
trusted (``staticmap.poses.start``): the start of a drive, while the local map holds the
ground rings of one viewpoint only. Each step is a left increment ``exp(dx) @ pose`` with
``dx = (translation, rotation vector)``; the Jacobian of one residual is ``(n, p x n)`` with
``p`` the point in the world frame.
"""

from __future__ import annotations

import logging

import numpy as np
from scipy.spatial.transform import Rotation

from staticmap.poses.planes import PlaneReference, row_cross

log = logging.getLogger(__name__)

# Fewer matched points than this: no step (the result is the initial pose).
MIN_MATCHES = 30
# Planes are matched again once the pose moved this many kernels from where they were matched.
REMATCH = 0.25
# Metres a radian of rotation counts for, in that distance (a point at 20 m range).
LEVER = 20.0
# Levenberg damping, relative to the mean curvature: no step along an unconstrained direction.
_DAMPING = 1e-3


def plane_jacobian(points: np.ndarray, normals: np.ndarray) -> np.ndarray:
    """(M, 6) Jacobian of point-to-plane residuals w.r.t. a left increment (t, rotation)."""
    return np.c_[normals, row_cross(points, normals)]


def increment(step: np.ndarray) -> np.ndarray:
    """4x4 rigid transform of a 6-vector (translation, rotation vector)."""
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_rotvec(step[3:]).as_matrix()
    transform[:3, 3] = step[:3]
    return transform


def _moved(anchor: np.ndarray, pose: np.ndarray) -> float:
    """How far ``pose`` is from ``anchor``: metres, a radian counted as ``LEVER`` metres."""
    delta = np.linalg.inv(anchor) @ pose
    angle = np.arccos(np.clip((np.trace(delta[:3, :3]) - 1.0) / 2.0, -1.0, 1.0))
    return float(np.linalg.norm(delta[:3, 3]) + LEVER * angle)


def refine_point_to_plane(
    source: np.ndarray,
    pose: np.ndarray,
    reference: PlaneReference,
    max_distance: float,
    kernel: float,
    iterations: int = 30,
    tolerance: float = 1e-4,
) -> tuple[np.ndarray, bool]:
    """``pose`` refined so that ``source`` (sensor frame) lies on the reference's planes.

    Correspondences farther than ``max_distance`` are left out, the rest weighted
    ``1 / (1 + (r / kernel)^2)``. The planes are matched again only once the pose has moved
    ``REMATCH`` kernels from where they were matched, and once more before convergence is
    declared. Returns the pose and whether the steps converged (under ``tolerance``) within
    ``iterations``; too few matches: the pose as given, False."""
    pose = np.array(pose, dtype=np.float64)
    anchor = None
    for _ in range(iterations):
        fresh = anchor is None or _moved(anchor, pose) > REMATCH * kernel
        if fresh:
            matches = reference.match(source, pose, max_distance)
            if len(matches.points) < MIN_MATCHES:
                log.debug("point-to-plane: %d matches, no step", len(matches.points))
                return pose, False
            anchor, local = pose, np.asarray(source, np.float64)[matches.matched]
        points = local @ pose[:3, :3].T + pose[:3, 3]
        residuals = np.einsum("mi,mi->m", matches.normals, points - matches.centroids)
        jacobian = plane_jacobian(points, matches.normals)
        weights = 1.0 / (1.0 + (residuals / kernel) ** 2)
        hessian = jacobian.T @ (jacobian * weights[:, None])
        hessian += _DAMPING * np.trace(hessian) / 6.0 * np.eye(6)  # a plane leaves 3 free
        gradient = jacobian.T @ (weights * residuals)
        try:
            step = -np.linalg.solve(hessian, gradient)
        except np.linalg.LinAlgError:
            return pose, False
        pose = increment(step) @ pose
        if np.linalg.norm(step) < tolerance:
            if fresh:
                return pose, True
            anchor = None  # settled on planes matched elsewhere: match here and go on
    return pose, False
