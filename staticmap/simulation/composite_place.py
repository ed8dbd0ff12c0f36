"""Whether an object may go where it is placed: its footprint, clear of real structure and the ego.

An object's footprint is a row of circles along its longer side that covers its x/y outline. A path
is clear when, at every scan time, no circle comes within ``ego_clearance`` of the ego vehicle (a
segment ``ego_reach`` ahead of and behind the sensor, along its heading), and, while the object
is within ``VIEW_RANGE`` of the sensor, no circle overlaps a taken cell of the background (a
wall, a hedge, a parked car) and, within ``SEEN_RANGE``, the ground at its centre was seen (not
the blind space behind a facade). Farther away it may pass where the background is unknown.
With ``apart``, placed objects (``add``) also keep ``object_gap`` from each other at every scan time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from staticmap.simulation.composite_ground import BackgroundGrid
from staticmap.simulation.composite_paths import Mover, Parts

SEEN_RANGE = 40.0  # metres within which an object must stand on ground the background saw
VIEW_RANGE = 80.0  # metres within which an object must keep clear of real structure


@dataclass(frozen=True)
class Footprint:
    centres: np.ndarray  # (n, 2) circle centres in the object's frame (x along its travel)
    radius: float


def footprint(parts: Parts) -> Footprint:
    """Circles along the longer side of the parts' x/y bounding box that cover it."""
    xy = np.concatenate([vertices[:, :2] for vertices, _ in parts])
    low, high = xy.min(axis=0), xy.max(axis=0)
    long_axis = int(np.argmax(high - low))
    length, width = (
        float(high[long_axis] - low[long_axis]),
        float(high[1 - long_axis] - low[1 - long_axis]),
    )
    count = max(1, int(np.ceil(2 * length / max(width, 0.1))))
    spacing = length / count
    centres = np.empty((count, 2))
    centres[:, long_axis] = low[long_axis] + spacing * (np.arange(count) + 0.5)
    centres[:, 1 - long_axis] = (low[1 - long_axis] + high[1 - long_axis]) / 2
    return Footprint(centres, float(np.hypot(width / 2, spacing / 2)))


def circles(xy: np.ndarray, yaw: np.ndarray, shape: Footprint) -> np.ndarray:
    """World x/y of the footprint's circle centres, (T, n, 2), at positions ``xy`` and ``yaw``s."""
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    x, y = shape.centres[:, 0][None], shape.centres[:, 1][None]
    return xy[:, None, :] + np.stack([c * x - s * y, s * x + c * y], axis=-1)


class PathCheck:
    """Clear paths on one background, seen by a sensor at ``poses`` at ``times``."""

    def __init__(
        self,
        grid: BackgroundGrid,
        poses: np.ndarray,
        times: np.ndarray,
        ego_clearance: float,
        ego_reach: float,
        object_gap: float = 0.3,
    ):
        self.grid = grid
        self.times = np.asarray(times, np.float64)
        self.sensor = poses[:, :2, 3]
        heading = np.arctan2(poses[:, 1, 0], poses[:, 0, 0])
        self.forward = np.stack([np.cos(heading), np.sin(heading)], axis=1)
        self.ego_clearance = ego_clearance
        self.ego_reach = ego_reach
        self.object_gap = object_gap
        self._others = np.empty((len(self.times), 0, 2))  # placed objects' circle centres
        self._radii = np.empty(0)  # and their radii

    def _world(self, mover: Mover, shape: Footprint) -> tuple[np.ndarray, np.ndarray]:
        xy, yaw = mover.poses(self.times)
        return xy, circles(xy, yaw, shape)

    def add(self, mover: Mover, shape: Footprint) -> None:
        """Keep later objects clear of ``mover`` (``clear(..., apart=True)``)."""
        world = self._world(mover, shape)[1]
        self._others = np.concatenate([self._others, world], axis=1)
        self._radii = np.concatenate([self._radii, np.full(world.shape[1], shape.radius)])

    def free(self, xy: np.ndarray, yaw: np.ndarray, shape: Footprint) -> np.ndarray:
        """Per position: the footprint overlaps no taken cell and its centre's ground was seen."""
        world = circles(xy, yaw, shape)
        room = self.grid.clearance(world.reshape(-1, 2)).reshape(world.shape[:2])
        return (room >= shape.radius).all(axis=1) & self.grid.seen(xy)

    def clear(self, mover: Mover, shape: Footprint, apart: bool = True) -> bool:
        """The whole path of ``mover`` is clear (the module's rule; ``apart``: of the objects
        placed before too)."""
        xy, world = self._world(mover, shape)
        if apart and len(self._radii):
            between = np.linalg.norm(world[:, :, None, :] - self._others[:, None, :, :], axis=-1)
            if np.any(between < shape.radius + self._radii + self.object_gap):
                return False
        relative = world - self.sensor[:, None, :]
        along = np.clip(
            np.einsum("tnk,tk->tn", relative, self.forward), -self.ego_reach, self.ego_reach
        )
        nearest = self.sensor[:, None, :] + along[..., None] * self.forward[:, None, :]
        if np.any(np.linalg.norm(world - nearest, axis=-1) < shape.radius + self.ego_clearance):
            return False
        distance = np.linalg.norm(xy - self.sensor, axis=1)
        view = distance < VIEW_RANGE
        room = self.grid.clearance(world[view].reshape(-1, 2))
        if np.any(room < shape.radius):
            return False
        return bool(self.grid.seen(xy[distance < SEEN_RANGE]).all())
