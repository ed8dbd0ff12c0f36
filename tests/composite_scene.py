"""A tiny static background for the composition tests: a standing 16-beam sensor, ground and a wall.

The sensor stands at the origin, 1.7 m above a flat ground; a wall 8 m high (every beam reaches it) runs along x at y = 12.
Every scan is the same (the world is static), so a point shadowed in one scan must come back,
identical, once the object has gone. Rays that reach neither ground nor wall return nothing.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.datasets.base import ScanSequence
from staticmap.scan import Scan
from staticmap.simulation.composite_objects import Mover
from staticmap.simulation.composite_rays import REAL  # noqa: F401  (re-exported for the tests)

HEIGHT, WALL_Y, WALL_TOP = 1.7, 12.0, 8.0
BEAMS, COLUMNS = 16, 720


def background_points() -> np.ndarray:
    """The one static scan (sensor frame): wall hits, else ground hits within 60 m."""
    elevation = np.deg2rad(np.linspace(15.0, -15.0, BEAMS))
    azimuth = (np.arange(COLUMNS) + 0.5) / COLUMNS * 2 * np.pi - np.pi
    el, az = np.meshgrid(elevation, azimuth, indexing="ij")
    d = np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)
    points = []
    with np.errstate(divide="ignore", invalid="ignore"):
        t_wall = np.where(d[:, 1] > 1e-6, WALL_Y / d[:, 1], np.inf)
        z_wall = d[:, 2] * t_wall
        t_wall = np.where((z_wall > -HEIGHT) & (z_wall < WALL_TOP - HEIGHT), t_wall, np.inf)
        t_ground = np.where(d[:, 2] < -1e-6, -HEIGHT / d[:, 2], np.inf)
    t = np.minimum(t_wall, t_ground)
    hit = t < 60.0
    points = d[hit] * t[hit, None]
    return points.astype(np.float32)


class StaticBackground(ScanSequence):
    """``frames`` identical scans of the standing sensor, labelled static (9), 10 Hz."""

    format = "test"

    def __init__(self, frames: int = 10):
        self.path = Path("static-background")
        self.frames = frames
        self.points = background_points()
        self.poses = np.repeat(np.eye(4)[None], frames, axis=0)
        self.timestamps = np.arange(frames) * 0.1

    def __len__(self) -> int:
        return self.frames

    @property
    def has_labels(self) -> bool:
        return True

    def _read(self, index: int) -> Scan:
        return Scan(
            points=self.points.copy(),
            index=index,
            timestamp=float(self.timestamps[index]),
            intensity=np.full(len(self.points), 0.3, np.float32),
            labels=np.full(len(self.points), 9, np.uint32),
            pose=self.poses[index],
        )


def box_mover(
    instance: int,
    start_xy,
    velocity_xy,
    length: float = 4.0,
    width: float = 2.0,
    height: float = 1.5,
    frames: int = 10,
    kind: str = "generic",
) -> Mover:
    """A box (other-vehicle: 259 moving, 20 at rest) moving at a constant velocity (zero: standing)."""
    from staticmap.simulation import agents, shapes

    steps = int((frames * 0.1 + 1.0) / agents._DT) + 2
    speed = float(np.hypot(*velocity_xy))
    direction = np.asarray(velocity_xy, np.float64) / speed if speed else np.zeros(2)
    return Mover(
        kind=kind,
        parts=[shapes.box(length, width, height)],
        moving_semantic=259,
        static_semantic=20,
        instance=instance,
        reflectivity=0.5,
        start_xy=np.asarray(start_xy, np.float64),
        direction_xy=direction,
        distance=np.arange(steps) * agents._DT * speed,
        yaw0=0.0,
    )
