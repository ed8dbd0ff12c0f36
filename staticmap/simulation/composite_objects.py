"""What composition inserts into real scans: object meshes by kind, their labels and speeds.

Kinds: the simulator's own meshes (car, person, cyclist), larger vehicles (van, bus), a car
towing a trailer, a moving fence segment and the generic primitives (boxes, cylinders, convex
blobs). Their paths (``Track``, ``Mover``) live in ``composite_paths``.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation import shapes
from staticmap.simulation.composite_paths import Mover, Parts, Track
from staticmap.simulation.generic import generic_parts
from staticmap.simulation.scene import car_parts, person_parts

__all__ = ["KINDS", "Mover", "Parts", "Track", "object_parts"]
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
