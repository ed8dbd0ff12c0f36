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
        variances, axes = np.linalg.eigh(covariance)
        planar = variances[:, 0] <= self.planarity * np.maximum(variances[:, 1], 1e-12)
        matched[near[planar]] = True
        return PlaneMatches(matched, world[near[planar]], centroids[planar], axes[planar, :, 0])
