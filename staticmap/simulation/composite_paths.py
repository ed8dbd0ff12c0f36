"""Where a composited object is over time: a track along the background's trajectory, and movers.

``Track`` is the background's trajectory in x/y with arc length, extended straight at both ends;
a ``Mover`` follows it (along the street, either direction, at a lateral offset), crosses it on a
straight line, or stands. ``Mover.poses`` gives its x/y and yaw at many times at once (the
placement checks every scan time); ``Mover.pose`` one time (the meshes).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from staticmap.simulation import agents

Parts = list[tuple[np.ndarray, np.ndarray]]


class Track:
    """A polyline in x/y with arc length: the background's trajectory, extended at both ends."""

    def __init__(self, xy: np.ndarray, heading: float, extend: float = 150.0):
        keep = [0]
        for i in range(1, len(xy)):
            if np.hypot(*(xy[i] - xy[keep[-1]])) > 0.5:
                keep.append(i)
        points = xy[keep]
        if len(points) < 2:  # a standing sensor: a straight street along its heading
            direction = np.array([np.cos(heading), np.sin(heading)])
            points = np.stack([xy[0], xy[0] + direction])
        start = points[0] - extend * _unit(points[1] - points[0])
        end = points[-1] + extend * _unit(points[-1] - points[-2])
        self.points = np.concatenate([[start], points, [end]])
        self.arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(self.points, axis=0).T))])
        self.origin = float(self.arc[1])  # arc length of the first pose

    def frame(
        self, s: np.ndarray | float, offset: np.ndarray | float = 0.0
    ) -> tuple[np.ndarray, np.ndarray]:
        """Points at arc lengths ``s`` moved ``offset`` to the left, and the unit tangents there."""
        s = np.clip(np.atleast_1d(np.asarray(s, np.float64)), 0.0, self.arc[-1])
        segment = np.clip(np.searchsorted(self.arc, s, side="right") - 1, 0, len(self.arc) - 2)
        delta = self.points[segment + 1] - self.points[segment]
        tangent = delta / np.maximum(np.hypot(*delta.T), 1e-9)[:, None]
        base = self.points[segment] + tangent * (s - self.arc[segment])[:, None]
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], 1)
        return base + normal * np.atleast_1d(offset)[:, None], tangent


def _unit(v: np.ndarray) -> np.ndarray:
    return v / max(float(np.hypot(*v)), 1e-9)


@dataclass
class Mover:
    """One inserted object: its mesh, labels and where it is at every time."""

    kind: str
    parts: Parts
    moving_semantic: int
    static_semantic: int
    instance: int
    reflectivity: float
    start_xy: np.ndarray  # position at distance 0
    direction_xy: np.ndarray  # unit direction of travel (across paths); None-like zeros for along
    distance: np.ndarray  # travelled distance every agents._DT seconds (zeros: standing)
    along: Track | None = None  # follows the track (start_s, offset, sign) when set
    start_s: float = 0.0
    offset: float = 0.0
    sign: int = 1
    yaw0: float = 0.0  # standing copies: their fixed heading

    def _steps(self, t: np.ndarray) -> np.ndarray:
        return np.clip(
            (np.asarray(t, np.float64) / agents._DT).astype(np.int64), 0, len(self.distance) - 2
        )

    def speed(self, t: float) -> float:
        i = int(self._steps(np.array([t]))[0])
        return float((self.distance[i + 1] - self.distance[i]) / agents._DT)

    def poses(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x/y positions (T, 2), yaws (T,)) at ``times`` (seconds from the first scan)."""
        times = np.atleast_1d(np.asarray(times, np.float64))
        travelled = self.distance[self._steps(times)]
        if self.along is not None:
            xy, tangent = self.along.frame(self.start_s + self.sign * travelled, self.offset)
            yaw = np.arctan2(tangent[:, 1], tangent[:, 0]) + (np.pi if self.sign < 0 else 0.0)
            return xy, yaw
        if not np.any(self.direction_xy):
            return np.repeat(self.start_xy[None], len(times), 0), np.full(len(times), self.yaw0)
        yaw = float(np.arctan2(self.direction_xy[1], self.direction_xy[0]))
        return self.start_xy + self.direction_xy * travelled[:, None], np.full(len(times), yaw)

    def pose(self, t: float) -> tuple[np.ndarray, float]:
        """(x/y position, yaw) at time ``t`` (seconds from the first scan)."""
        xy, yaw = self.poses(np.array([t]))
        return xy[0], float(yaw[0])

    def semantic(self, t: float) -> int:
        """Moving while it moves (above 0.1 m/s), its static class while it stands."""
        return self.moving_semantic if self.speed(t) >= 0.1 else self.static_semantic
