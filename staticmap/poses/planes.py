"""Reference points with local planes: the correspondences of point-to-plane registration.

A scan point at a candidate pose is paired with the ``neighbours`` nearest reference points;
their centroid and the normal of their best-fitting plane (smallest principal axis) give the
residual ``n . (p - c)``. A correspondence is kept only where all neighbours lie within
``max_distance`` and they do lie on a plane (smallest principal variance under ``planarity``
times the middle one), so a scattered neighbourhood gives no residual and no constraint.

Point-to-plane residuals do not care where along a surface the points were sampled: the rings
a LiDAR draws on the road, which follow the sensor when it moves and pitch with it, give
height, roll and pitch, never a step along the road. (Point-to-point ICP matches ring to ring
and slips when the map holds the rings of one viewpoint only: a start from standstill.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import cKDTree


@dataclass
class PlaneMatches:
    """Correspondences of a scan at a pose: which points matched, and their planes."""

    matched: np.ndarray  # (N,) bool over the scan's points
    points: np.ndarray  # (M, 3) the matched points in the world frame
    centroids: np.ndarray  # (M, 3)
    normals: np.ndarray  # (M, 3) unit normals

    @property
    def residuals(self) -> np.ndarray:
        """(M,) signed point-to-plane distances, metres."""
        return np.einsum("mi,mi->m", self.normals, self.points - self.centroids)


def plane_axes(covariance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (M, 3), ascending, and the smallest one's unit eigenvector (M, 3) of
    symmetric 3x3 matrices, in closed form (several times faster than ``np.linalg.eigh``,
    which pays a LAPACK call per matrix): the trigonometric solution of the characteristic
    cubic, and the eigenvector as the longest cross product of two rows of ``A - lambda I``."""
    a = np.asarray(covariance, dtype=np.float64)
    xx, yy, zz = a[:, 0, 0], a[:, 1, 1], a[:, 2, 2]
    xy, xz, yz = a[:, 0, 1], a[:, 0, 2], a[:, 1, 2]
    mean = (xx + yy + zz) / 3.0
    dx, dy, dz = xx - mean, yy - mean, zz - mean
    off = xy * xy + xz * xz + yz * yz
    scale = np.sqrt((dx * dx + dy * dy + dz * dz + 2.0 * off) / 6.0)
    safe = np.where(scale > 0, scale, 1.0)
    # det(A - mean I) / scale^3 / 2: the cosine of three times the angle of the roots
    det = dx * (dy * dz - yz * yz) - xy * (xy * dz - yz * xz) + xz * (xy * yz - dy * xz)
    angle = np.arccos(np.clip(det / (2.0 * safe**3), -1.0, 1.0)) / 3.0
    largest = mean + 2.0 * scale * np.cos(angle)
    smallest = mean + 2.0 * scale * np.cos(angle + 2.0 * np.pi / 3.0)
    values = np.stack([smallest, 3.0 * mean - largest - smallest, largest], axis=1)
    # rows of A - smallest I; their cross products are parallel to the eigenvector
    r0 = np.stack([xx - smallest, xy, xz], axis=1)
    r1 = np.stack([xy, yy - smallest, yz], axis=1)
    r2 = np.stack([xz, yz, zz - smallest], axis=1)
    crosses = np.stack([row_cross(r0, r1), row_cross(r0, r2), row_cross(r1, r2)], axis=1)
    lengths = np.einsum("mki,mki->mk", crosses, crosses)
    best = np.argmax(lengths, axis=1)
    picked = np.arange(len(a))
    longest = np.sqrt(lengths[picked, best])
    axis = crosses[picked, best] / np.where(longest > 0, longest, 1.0)[:, None]
    axis[longest == 0] = [0.0, 0.0, 1.0]  # isotropic (or empty): any axis will do
    return values, axis


def row_cross(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Row-wise cross product of (M, 3) arrays (``np.cross`` is several times slower)."""
    return np.stack(
        [
            u[:, 1] * v[:, 2] - u[:, 2] * v[:, 1],
            u[:, 2] * v[:, 0] - u[:, 0] * v[:, 2],
            u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0],
        ],
        axis=1,
    )


class PlaneReference:
    """World-frame reference points (a local map, the previous scan) in a k-d tree."""

    def __init__(self, points: np.ndarray, neighbours: int = 8, planarity: float = 0.25):
        self.points = np.asarray(points, dtype=np.float64)
        self.neighbours = neighbours
        self.planarity = planarity
        # Unbalanced, uncompacted: about half the build time, queries as fast.
        self.tree = cKDTree(self.points, balanced_tree=False, compact_nodes=False)

    def __len__(self) -> int:
        return len(self.points)

    def match(self, source: np.ndarray, pose: np.ndarray, max_distance: float) -> PlaneMatches:
        """Planes for ``source`` (sensor frame, (N,3)) put in the world frame by ``pose``."""
        world = np.asarray(source, np.float64) @ pose[:3, :3].T + pose[:3, 3]
        k = min(self.neighbours, len(self.points))
        matched = np.zeros(len(world), dtype=bool)
        if k < 3:
            empty = np.zeros((0, 3))
            return PlaneMatches(matched, empty, empty, empty)
        distance, index = self.tree.query(world, k=k, distance_upper_bound=max_distance)
        near = np.flatnonzero(np.isfinite(distance).all(axis=1))
        group = self.points[index[near]]
        centroids = group.mean(axis=1)
        spread = group - centroids[:, None]
        covariance = np.einsum("mki,mkj->mij", spread, spread) / k
        variances, normals = plane_axes(covariance)
        planar = variances[:, 0] <= self.planarity * np.maximum(variances[:, 1], 1e-12)
        matched[near[planar]] = True
        return PlaneMatches(matched, world[near[planar]], centroids[planar], normals[planar])
