"""Loop closures: place recognition on local maps (map_closures), verified by ICP and overlap.

Scans are accumulated, with their odometry poses, into local maps of ``local_map_distance``
metres of travel (voxelised at ``voxel_size``). Unlike map_closures' own pipeline, a map
does not inherit the previous map's points: two maps that share points would agree with
each other however wrong the odometry that placed them, so a closure between them would only
confirm the drift it should correct. Each finished local map is a query to
map_closures (BEV density image, ORB features, HBST matching, 2D RANSAC), which also adds it
to its database. Every candidate is then verified geometrically: point-to-plane ICP between
the two local maps (open3d), started from the candidate's pose, must converge with a small
residual, and the aligned maps must overlap (shared voxels over the smaller map) by at least
``min_overlap``. A verified candidate becomes a ``Closure`` between the two maps' anchor scans.

map_closures aligns each map to its local ground with a fit that only uses points within one
density-map cell of z = 0, so maps are handed over shifted down to the ground below the
anchor (sensor frames sit a sensor height above it); the shift is undone on the result.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, Field

log = logging.getLogger(__name__)


@dataclass
class Closure:
    """A verified loop closure between two scans.

    relative_pose: (4,4) pose of scan ``source`` in the frame of scan ``target``
    (T_target_source); the graph gets BetweenFactorPose3(target, source, relative_pose).
    """

    source: int
    target: int
    relative_pose: np.ndarray
    inliers: int = 0
    fitness: float = 0.0
    rmse: float = 0.0
    overlap: float = 0.0

    def as_dict(self) -> dict:
        return {
            "source": self.source, "target": self.target,
            "relative_pose": np.asarray(self.relative_pose).round(6).tolist(),
            "inliers": self.inliers, "fitness": round(self.fitness, 4),
            "rmse": round(self.rmse, 4), "overlap": round(self.overlap, 4),
        }


class LoopClosureConfig(BaseModel):
    """Local maps, place recognition and verification thresholds."""

    local_map_distance: float = Field(20.0, gt=0, description="m of travel per local map")
    voxel_size: float = Field(0.5, gt=0, description="local map voxel = density map cell, m")
    inliers_threshold: int = Field(5, ge=3, description="map_closures RANSAC inliers")
    icp_distance: float = Field(1.0, gt=0, description="ICP correspondence distance, m")
    max_rmse: float = Field(0.35, gt=0, description="ICP inlier RMSE, m")
    min_fitness: float = Field(0.3, gt=0, le=1, description="ICP fitness (matched share)")
    min_overlap: float = Field(0.4, gt=0, le=1, description="shared voxels / smaller map")
    max_icp_correction: float = Field(3.0, gt=0, description="m ICP may move the candidate")


@dataclass
class LocalMap:
    """A finished local map: its anchor scan (the map frame) and its voxelised points."""

    id: int
    anchor: int
    scans: tuple[int, int]
    points: np.ndarray = field(repr=False)
    ground: float = 0.0


class LoopDetector:
    """Feed it every registered scan in order; ``finish()`` returns the verified closures."""

    def __init__(self, config: LoopClosureConfig, max_range: float):
        from map_closures.config import MapClosuresConfig
        from map_closures.map_closures import MapClosures
        from map_closures.voxel_map import VoxelMap

        self.config = config
        self.max_range = max_range
        self._places = MapClosures(
            MapClosuresConfig(
                density_map_resolution=config.voxel_size, inliers_threshold=config.inliers_threshold
            )
        )
        self._voxels = VoxelMap(config.voxel_size, max_range)
        self.local_maps: list[LocalMap] = []
        self.candidates = 0
        self.closures: list[Closure] = []
        self._anchor_pose: np.ndarray | None = None
        self._anchor = self._last = 0
        self._last_pose = np.eye(4)

    def add(self, index: int, points: np.ndarray, pose: np.ndarray) -> None:
        """Integrate a scan (deskewed, sensor frame) with its odometry pose."""
        if self._anchor_pose is None:
            self._anchor_pose, self._anchor = pose.copy(), index
        in_map = np.linalg.inv(self._anchor_pose) @ pose
        if len(points):
            self._voxels.integrate_frame(np.asarray(points, np.float64), in_map)
        self._last, self._last_pose = index, pose
        if np.linalg.norm(in_map[:3, 3]) > self.config.local_map_distance:
            self._close_local_map(next_anchor_pose=pose, next_anchor=index)

    def finish(self) -> list[Closure]:
        """Query the last partial local map and return every verified closure."""
        if self._anchor_pose is not None and self._voxels.num_voxels() > 0:
            self._close_local_map(next_anchor_pose=None, next_anchor=None)
        return self.closures

    def _close_local_map(self, next_anchor_pose, next_anchor) -> None:
        from staticmap.loop_verify import ground_height, verify_candidate

        points = self._voxels.point_cloud()
        ground = ground_height(points)
        local = LocalMap(len(self.local_maps), self._anchor, (self._anchor, self._last),
                         points.astype(np.float32), ground)
        self.local_maps.append(local)
        shifted = points - [0.0, 0.0, ground]
        for candidate in self._places.get_closures(local.id, shifted):
            if candidate.number_of_inliers < self.config.inliers_threshold:
                continue
            self.candidates += 1
            reference = self.local_maps[candidate.source_id]
            # map_closures' pose maps reference-map points into the query map (shifted frames).
            t_query_ref = (
                _shift(-ground) @ np.asarray(candidate.pose) @ _shift(reference.ground)
            )
            closure = verify_candidate(reference, local, t_query_ref, self.config)
            if closure is not None:
                closure.inliers = int(candidate.number_of_inliers)
                self.closures.append(closure)
        # The next local map starts empty: maps that shared points would only echo the
        # odometry that placed those points, and a closure must be an independent measurement.
        self._voxels.clear()
        if next_anchor_pose is not None:
            self._anchor_pose, self._anchor = next_anchor_pose.copy(), next_anchor


def _shift(dz: float) -> np.ndarray:
    """Translation by (0, 0, -dz): from a map frame to the same frame moved to height dz."""
    shift = np.eye(4)
    shift[2, 3] = -dz
    return shift
