"""What loop detection produces: local maps and the closures verified between them."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

SOURCES = ("map_closures", "proximity")  # the loop candidate sources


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
    origins: tuple[str, ...] = ()  # the candidate sources that proposed this pair of maps
    maps: tuple[int, int] = (-1, -1)  # (query, reference) local map ids

    def as_dict(self) -> dict:
        return {
            "source": self.source,
            "target": self.target,
            "origins": list(self.origins),
            "maps": list(self.maps),
            "relative_pose": np.asarray(self.relative_pose).round(6).tolist(),
            "inliers": self.inliers,
            "fitness": round(self.fitness, 4),
            "rmse": round(self.rmse, 4),
            "overlap": round(self.overlap, 4),
        }


@dataclass
class LocalMap:
    """A finished local map: its anchor scan (the map frame) and its voxelised points."""

    id: int
    anchor: int
    scans: tuple[int, int]
    points: np.ndarray = field(repr=False)
    ground: float = 0.0
    pose: np.ndarray = field(default_factory=lambda: np.eye(4), repr=False)  # odometry, anchor
    travel: float = 0.0  # odometry path length at the anchor, m
    centre: np.ndarray = field(
        default_factory=lambda: np.zeros(3), repr=False
    )  # mean scan position
