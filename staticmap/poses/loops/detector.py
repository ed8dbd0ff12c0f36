"""Loop closures: candidates from place recognition on local maps (map_closures) and from the
odometry trajectory's proximity (``loop_proximity``), all verified by the same ICP and overlap.

Scans are accumulated, with their odometry poses, into local maps of ``local_map_distance``
metres of travel (voxelised at ``voxel_size``). Unlike map_closures' own pipeline, a map
does not inherit the previous map's points: two maps that share points would agree with
each other however wrong the odometry that placed them, so a closure between them would only
confirm the drift it should correct. Each finished local map is a query to
map_closures (BEV density image, ORB features, HBST matching, 2D RANSAC), which also adds it
to its database; the proximity source proposes the nearest earlier maps by the odometry
prior (``LoopClosureConfig.sources`` picks one source or both). Every candidate is then
verified geometrically: point-to-plane ICP between
the two local maps (open3d), started from the candidate's pose, must converge with a small
residual, and the aligned maps must overlap (shared voxels over the smaller map) by at least
``min_overlap``. A verified candidate becomes a ``Closure`` between the two maps' anchor scans.

map_closures aligns each map to its local ground with a fit that only uses points within one
density-map cell of z = 0, so maps are handed over shifted down to the ground below the
anchor (sensor frames sit a sensor height above it); the shift is undone on the result.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from pydantic import BaseModel, Field

from staticmap.poses.loops.closure import SOURCES, Closure, LocalMap
from staticmap.poses.loops.proximity import (
    Correction,
    ProximityConfig,
    correction_from,
    proximity_candidates,
)

__all__ = ["LoopClosureConfig", "LoopDetector"]


class LoopClosureConfig(BaseModel):
    """Local maps, place recognition and verification thresholds."""

    local_map_distance: float = Field(20.0, gt=0, description="m of travel per local map")
    voxel_size: float = Field(0.5, gt=0, description="local map voxel = density map cell, m")
    inliers_threshold: int = Field(5, ge=3, description="map_closures RANSAC inliers")
    icp_distance: float = Field(1.0, gt=0, description="ICP correspondence distance, m")
    max_rmse: float = Field(
        0.4,
        gt=0,
        description="ICP inlier RMSE, m: point-to-point over the "
        "1 m correspondences; sparse 32-beam maps of a true revisit reach 0.37 "
        "(rings far apart), a wrong alignment spreads towards 0.58 (uniform)",
    )
    min_fitness: float = Field(0.3, gt=0, le=1, description="ICP fitness (matched share)")
    min_overlap: float = Field(0.4, gt=0, le=1, description="shared voxels / smaller map")
    max_icp_correction: float = Field(3.0, gt=0, description="m ICP may move the candidate")
    sources: Literal["map_closures", "proximity", "both"] = Field(
        "both", description="candidate sources: place recognition, the odometry prior, or both"
    )
    passes: int = Field(
        2,
        ge=1,
        description="rounds of proximity candidates (``poses.loop_passes``): after the pose "
        "graph has used the first round's closures the drift around them is corrected, so the "
        "maps just before a revisit's first closure, whose prior was 7-10 m and 7-12 deg off with "
        "0.03 deg/m of yaw drift (too far for the ICP), are proposed again from the smoothed poses",
    )
    proximity: ProximityConfig = ProximityConfig()


class LoopDetector:
    """Feed it every registered scan in order; ``finish()`` returns the verified closures.

    ``counts[source]`` holds the candidates each source proposed and how many were verified
    (a pair both sources propose counts for both, and is verified once per distinct guess).
    """

    def __init__(self, config: LoopClosureConfig, max_range: float):
        from map_closures.config import MapClosuresConfig
        from map_closures.map_closures import MapClosures
        from map_closures.voxel_map import VoxelMap

        self.config = config
        self.max_range = max_range
        self.sources = SOURCES if config.sources == "both" else (config.sources,)
        self._places = MapClosures(
            MapClosuresConfig(
                density_map_resolution=config.voxel_size, inliers_threshold=config.inliers_threshold
            )
        )
        self._voxels = VoxelMap(config.voxel_size, max_range)
        self.local_maps: list[LocalMap] = []
        self.counts = {source: {"candidates": 0, "verified": 0} for source in self.sources}
        self.closures: list[Closure] = []
        self.tried: dict[tuple[int, int], list[np.ndarray]] = {}  # (query, reference) -> guesses
        self.rounds: list[int] = []  # closures verified per round (``passes.close_loops``)
        self.round_seconds = 0.0  # time of the rounds after the first
        self._correction: Correction | None = None
        self._anchor_pose: np.ndarray | None = None
        self._anchor = self._last = 0
        self._anchor_travel = self._travel = 0.0
        self._last_pose: np.ndarray | None = None
        self._positions: list[np.ndarray] = []

    @property
    def candidates(self) -> int:
        """Candidates proposed by all sources together."""
        return sum(count["candidates"] for count in self.counts.values())

    def add(self, index: int, points: np.ndarray, pose: np.ndarray) -> None:
        """Integrate a scan (deskewed, sensor frame) with its odometry pose."""
        if self._last_pose is not None:
            self._travel += float(np.linalg.norm(pose[:3, 3] - self._last_pose[:3, 3]))
        if self._anchor_pose is None:
            self._anchor_pose, self._anchor, self._anchor_travel = pose.copy(), index, self._travel
        in_map = np.linalg.inv(self._anchor_pose) @ pose
        if len(points):
            self._voxels.integrate_frame(np.asarray(points, np.float64), in_map)
        self._last, self._last_pose = index, pose
        self._positions.append(pose[:3, 3].copy())
        if np.linalg.norm(in_map[:3, 3]) > self.config.local_map_distance:
            self._close_local_map()
            self._anchor_pose, self._anchor, self._anchor_travel = pose.copy(), index, self._travel

    def finish(self) -> list[Closure]:
        """Query the last partial local map and return every verified closure."""
        if self._anchor_pose is not None and self._voxels.num_voxels() > 0:
            self._close_local_map()
            self._anchor_pose = None
        return self.closures

    def _close_local_map(self) -> None:
        from staticmap.poses.loops.verify import ground_height

        points = self._voxels.point_cloud()
        ground = ground_height(points)
        local = LocalMap(
            len(self.local_maps),
            self._anchor,
            (self._anchor, self._last),
            points.astype(np.float32),
            ground,
            self._anchor_pose.copy(),
            self._anchor_travel,
            np.mean(self._positions, axis=0),
        )
        self._positions = []
        earlier = list(self.local_maps)
        self.local_maps.append(local)
        # Reference map id -> [(source, T_query_ref guess, RANSAC inliers)], place recognition first.
        proposals: dict[int, list[tuple[str, np.ndarray, int]]] = {}
        if "map_closures" in self.sources:
            for reference, guess, inliers in self._place_candidates(local):
                proposals.setdefault(reference.id, []).append(("map_closures", guess, inliers))
        if "proximity" in self.sources:
            for reference, guess in proximity_candidates(
                local, earlier, self.config.proximity, self._correction
            ):
                proposals.setdefault(reference.id, []).append(("proximity", guess, 0))
        for reference_id, offers in proposals.items():
            self._verify(self.local_maps[reference_id], local, offers)
        # The next local map starts empty: maps that shared points would only echo the
        # odometry that placed those points, and a closure must be an independent measurement.
        self._voxels.clear()

    def _place_candidates(self, local: LocalMap) -> list[tuple[LocalMap, np.ndarray, int]]:
        shifted = local.points.astype(np.float64) - [0.0, 0.0, local.ground]
        found = []
        for candidate in self._places.get_closures(local.id, shifted):
            if candidate.number_of_inliers < self.config.inliers_threshold:
                continue
            reference = self.local_maps[candidate.source_id]
            # map_closures' pose maps reference-map points into the query map (shifted frames).
            guess = _shift(-local.ground) @ np.asarray(candidate.pose) @ _shift(reference.ground)
            found.append((reference, guess, int(candidate.number_of_inliers)))
        return found

    def _verify(self, reference: LocalMap, local: LocalMap, offers: list) -> None:
        closure = self.verify_offers(reference, local, offers)
        if closure is not None:
            self._correction = correction_from(closure, local.pose, reference.pose, local.travel)

    def verify_offers(self, reference: LocalMap, local: LocalMap, offers: list) -> Closure | None:
        """ICP from each distinct (source, T_query_ref guess, inliers) offer until one passes the
        gates; the closure is counted per proposing source and kept in ``closures``."""
        from staticmap.poses.loops.verify import verify_candidate

        origins = tuple(source for source, _, _ in offers)
        for source in origins:
            self.counts[source]["candidates"] += 1
        tried = self.tried.setdefault((local.id, reference.id), [])
        for source, guess, _ in offers:
            if any(np.allclose(guess, seen, atol=0.05) for seen in tried):
                continue  # the same start gives the same ICP answer
            tried.append(guess)
            allowed = self.config.max_icp_correction
            if source == "proximity":
                proximity = self.config.proximity
                allowed = min(
                    allowed + proximity.icp_correction_per_m * (local.travel - reference.travel),
                    proximity.max_radius,
                )
            closure = verify_candidate(reference, local, guess, self.config, allowed)
            if closure is None:
                continue
            closure.origins, closure.maps = origins, (local.id, reference.id)
            closure.inliers = max(inliers for _, _, inliers in offers)
            for source in origins:
                self.counts[source]["verified"] += 1
            self.closures.append(closure)
            return closure
        return None


def _shift(dz: float) -> np.ndarray:
    """Translation by (0, 0, -dz): from a map frame to the same frame moved to height dz."""
    shift = np.eye(4)
    shift[2, 3] = -dz
    return shift
