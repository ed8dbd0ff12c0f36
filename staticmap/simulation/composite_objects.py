"""What composition inserts into real scans: object meshes by kind, and their world-frame paths.

Kinds: the simulator's own meshes (car, person, cyclist), larger vehicles (van, truck, bus), a car
towing a trailer, a moving fence segment and the generic primitives (boxes, cylinders, convex
blobs). Paths follow the background's own trajectory (along the street, either direction, at a
lateral offset) or cross it; speeds come from ``agents.speed_profile`` (stop-and-go included).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from staticmap.simulation import agents, shapes
from staticmap.simulation.generic import generic_parts
from staticmap.simulation.scene import car_parts, person_parts

Parts = list[tuple[np.ndarray, np.ndarray]]
# kind: (moving semantic, static semantic, speed range m/s, reflectivity range)
KINDS: dict[str, tuple[int, int, tuple[float, float], tuple[float, float]]] = {
    "car": (252, 10, (1.0, 15.0), (0.4, 0.8)),
    "van": (258, 18, (1.0, 13.0), (0.3, 0.8)),
    "bus": (257, 13, (1.0, 12.0), (0.3, 0.7)),
    "trailer": (259, 20, (1.0, 12.0), (0.2, 0.7)),
    "person": (254, 30, (0.4, 2.0), (0.2, 0.5)),
    "cyclist": (253, 31, (1.5, 8.0), (0.3, 0.6)),
    "fence": (259, 20, (0.3, 3.0), (0.15, 0.6)),
    "generic": (259, 20, (0.3, 12.0), (0.15, 0.8)),
}


def _box_at(length: float, width: float, height: float, x: float = 0.0, z: float = 0.0):
    vertices, triangles = shapes.box(length, width, height)
    return vertices + [x, 0.0, z], triangles


def object_parts(kind: str, rng: np.random.Generator) -> Parts:
    """Meshes (standing on z = 0, x along the direction of travel) of one object of ``kind``."""
    if kind == "car":
        return car_parts(rng.uniform(3.6, 5.2), rng.uniform(1.6, 2.0))
    if kind == "van":
        length, width = rng.uniform(5.0, 8.0), rng.uniform(1.9, 2.5)
        cab = rng.uniform(1.2, 1.8)
        return [
            _box_at(length - cab, width, rng.uniform(2.0, 3.2), -cab / 2, 0.35),
            _box_at(cab, width, rng.uniform(1.6, 2.2), (length - cab) / 2, 0.35),
        ]
    if kind == "bus":
        return [
            _box_at(rng.uniform(9.0, 13.0), rng.uniform(2.4, 2.6), rng.uniform(2.6, 3.2), 0.0, 0.35)
        ]
    if kind == "trailer":
        car = car_parts(rng.uniform(4.0, 4.8), rng.uniform(1.7, 1.9))
        length = rng.uniform(2.0, 5.0)
        gap = 2.4 + length / 2 + rng.uniform(0.6, 1.2)
        body = _box_at(length, rng.uniform(1.4, 2.2), rng.uniform(0.5, 2.2), -gap, 0.4)
        bar = _box_at(
            gap - 2.4 - length / 2 + 0.2, 0.1, 0.1, -2.4 - (gap - 2.4 - length / 2) / 2, 0.45
        )
        return [*car, body, bar]
    if kind == "person":
        return person_parts(rng.uniform(1.2, 1.95))
    if kind == "cyclist":
        return [_box_at(1.7, 0.5, 1.0), _box_at(0.5, 0.42, 0.75, -0.1, 1.0)]
    if kind == "fence":
        length, height = rng.uniform(2.0, 4.5), rng.uniform(1.0, 2.2)
        return [_box_at(0.08, length, height - 0.1, 0.0, 0.1), _box_at(0.6, 0.3, 0.1, 0.0, 0.0)]
    if kind == "generic":
        return generic_parts(rng)
    raise ValueError(f"unknown object kind {kind!r}; known: {', '.join(KINDS)}")


def footprint_radius(parts: Parts) -> float:
    """Radius in x/y of a circle around the object's origin that holds all of it."""
    return float(max(np.hypot(v[:, 0], v[:, 1]).max() for v, _ in parts))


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

    def _step(self, t: float) -> int:
        return max(0, min(int(t / agents._DT), len(self.distance) - 2))

    def speed(self, t: float) -> float:
        i = self._step(t)
        return float((self.distance[i + 1] - self.distance[i]) / agents._DT)

    def pose(self, t: float) -> tuple[np.ndarray, float]:
        """(x/y position, yaw) at time ``t`` (seconds from the first scan)."""
        travelled = float(self.distance[self._step(t)])
        if self.along is not None:
            xy, tangent = self.along.frame(self.start_s + self.sign * travelled, self.offset)
            yaw = float(np.arctan2(tangent[0, 1], tangent[0, 0])) + (
                np.pi if self.sign < 0 else 0.0
            )
            return xy[0], yaw
        if not np.any(self.direction_xy):
            return self.start_xy, self.yaw0
        yaw = float(np.arctan2(self.direction_xy[1], self.direction_xy[0]))
        return self.start_xy + self.direction_xy * travelled, yaw

    def semantic(self, t: float) -> int:
        """Moving while it moves (above 0.1 m/s), its static class while it stands."""
        return self.moving_semantic if self.speed(t) >= 0.1 else self.static_semantic
