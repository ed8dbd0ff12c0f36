"""The static world: buildings on both sides of the street, poles, trees, parked cars, people.

Everything is placed along the road loop with a seeded generator, so a seed gives one town.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation import road as cross
from staticmap.simulation import shapes
from staticmap.simulation.config import WorldConfig
from staticmap.simulation.road import RoadLoop
from staticmap.simulation.terrain import Terrain


def _heading(tangent: np.ndarray) -> float:
    return float(np.arctan2(tangent[1], tangent[0]))


def _clear_of_road(loop: RoadLoop, footprint_xy: np.ndarray, margin: float) -> bool:
    return bool(np.all(np.abs(loop.lateral_offset(footprint_xy)) >= margin))


def add_buildings(
    builder: shapes.MeshBuilder,
    loop: RoadLoop,
    terrain: Terrain,
    rng: np.random.Generator,
    extra_setback: float = 0.0,
    gap_scale: float = 1.0,
) -> list[int]:
    """Rows of boxes on both sides with varying setback, so facades have corners and gaps.

    ``extra_setback`` (m) widens the street between facades; ``gap_scale`` scales the gaps.

    Returns the solid indices of the building boxes (for glass facades)."""
    buildings = []
    for side in (+1, -1):
        s = rng.uniform(0, 10)
        while s < loop.length:
            length, gap = rng.uniform(8, 24), rng.uniform(1.5, 9) * gap_scale
            depth, height = rng.uniform(7, 13), rng.uniform(5, 18)
            setback = cross.BUILDING_LINE + extra_setback + rng.uniform(0, 3)
            centre_s = s + length / 2
            if not (loop.is_straight(s) and loop.is_straight(s + length)):
                s += 2.0  # step past the turn and try again
                continue
            xy, tangent = loop.frame(centre_s, side * (setback + depth / 2))
            yaw = _heading(tangent)
            vertices, triangles = shapes.box(length, depth, height)
            corners = shapes.place(vertices, yaw, [xy[0], xy[1], 0.0])[:, :2]
            if _clear_of_road(loop, corners, cross.BUILDING_LINE + extra_setback - 0.5):
                base = float(terrain.height(corners).min()) - 0.5
                vertices = shapes.place(
                    shapes.box(length, depth, height + 0.5)[0], yaw, [xy[0], xy[1], base]
                )
                buildings.append(
                    builder.add(vertices, triangles, 50, 0, float(rng.uniform(0.25, 0.45)))
                )
                add_facade_pillars(builder, loop, rng, s, length, side * setback, base, height)
            s += length + gap
    return buildings


def add_facade_pillars(
    builder: shapes.MeshBuilder,
    loop: RoadLoop,
    rng: np.random.Generator,
    start: float,
    length: float,
    offset: float,
    base: float,
    height: float,
) -> None:
    """Pilasters every few metres along a facade: real facades are not flat planes, and their
    relief is what pins odometry along the street."""
    spacing = rng.uniform(2.5, 6.0)
    depth = rng.uniform(0.25, 0.6)
    inward = -np.sign(offset)  # towards the street
    for along in np.arange(start + 0.3, start + length - 0.2, spacing):
        xy, tangent = loop.frame(along, offset + inward * depth / 2)
        vertices, triangles = shapes.box(0.45, depth, height)
        builder.add(
            shapes.place(vertices, _heading(tangent), [xy[0], xy[1], base + 0.5]),
            triangles,
            50,
            0,
            0.4,
        )


def add_verge_clutter(
    builder: shapes.MeshBuilder, loop: RoadLoop, terrain: Terrain, rng: np.random.Generator
) -> None:
    """Fence runs (51) and bushes (70) on the verge between the sidewalk and the buildings."""
    for side in (+1, -1):
        s = rng.uniform(0, 20)
        while s < loop.length:
            run = rng.uniform(4, 14)
            if loop.is_straight(s) and loop.is_straight(s + run):
                xy, tangent = loop.frame(s + run / 2, side * 14.0)
                z = float(terrain.height(xy)[0])
                vertices, triangles = shapes.box(run, 0.08, rng.uniform(0.8, 1.4))
                builder.add(
                    shapes.place(vertices, _heading(tangent), [xy[0], xy[1], z - 0.1]),
                    triangles,
                    51,
                    0,
                    0.3,
                )
            s += run + rng.uniform(10, 40)
        for _ in range(int(loop.length / 12)):
            xy, _ = loop.frame(rng.uniform(0, loop.length), side * rng.uniform(12.7, 13.9))
            z = float(terrain.height(xy)[0])
            radius = rng.uniform(0.4, 0.9)
            vertices, triangles = shapes.sphere(radius, rings=5, segments=8)
            builder.add(
                shapes.place(vertices * [1.0, 1.0, 0.8], 0.0, [xy[0], xy[1], z + radius * 0.5]),
                triangles,
                70,
                0,
                0.45,
                shapes.VEGETATION,
            )


def add_street_furniture(
    builder: shapes.MeshBuilder, loop: RoadLoop, terrain: Terrain, rng: np.random.Generator
) -> None:
    """Poles (some with signs) at the curb side of the sidewalk and trees on the verge."""
    for side in (+1, -1):
        s = rng.uniform(0, 15)
        while s < loop.length:
            xy, tangent = loop.frame(s, side * 12.0)
            z = float(terrain.height(xy)[0])
            height = rng.uniform(4.5, 8.0)
            vertices, triangles = shapes.cylinder(rng.uniform(0.07, 0.12), height)
            builder.add(shapes.place(vertices, 0.0, [xy[0], xy[1], z]), triangles, 80, 0, 0.55)
            if rng.random() < 0.4:
                vertices, triangles = shapes.box(0.1, 0.7, 0.7)
                builder.add(
                    shapes.place(vertices, _heading(tangent), [xy[0], xy[1], z + 2.2]),
                    triangles,
                    81,
                    0,
                    0.9,
                )
            s += rng.uniform(10, 25)
        s = rng.uniform(0, 10)
        while s < loop.length:
            xy, _ = loop.frame(s, side * rng.uniform(12.9, 13.7))
            z = float(terrain.height(xy)[0])
            trunk = rng.uniform(2.2, 3.5)
            vertices, triangles = shapes.cylinder(rng.uniform(0.12, 0.22), trunk + 0.5, sides=7)
            builder.add(shapes.place(vertices, 0.0, [xy[0], xy[1], z]), triangles, 71, 0, 0.3)
            radius = rng.uniform(1.1, 2.0)
            vertices, triangles = shapes.sphere(radius)
            builder.add(
                shapes.place(vertices, 0.0, [xy[0], xy[1], z + trunk + radius * 0.8]),
                triangles,
                70,
                0,
                0.45,
                shapes.VEGETATION,
            )
            s += rng.uniform(6, 18)


def car_parts(length: float, width: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """A car as body plus cabin, standing on z=0 (the body floats 0.3 m for the wheels)."""
    body_v, body_t = shapes.box(length, width, 0.8)
    cabin_v, cabin_t = shapes.box(length * 0.55, width - 0.12, 0.5)
    return [(body_v + [0, 0, 0.3], body_t), (cabin_v + [-0.1 * length, 0, 1.1], cabin_t)]


def person_parts(height: float) -> list[tuple[np.ndarray, np.ndarray]]:
    body_v, body_t = shapes.box(0.3, 0.45, height - 0.25)
    head_v, head_t = shapes.box(0.22, 0.2, 0.25)
    return [(body_v, body_t), (head_v + [0, 0, height - 0.25], head_t)]


def add_parked(
    builder: shapes.MeshBuilder,
    loop: RoadLoop,
    terrain: Terrain,
    rng: np.random.Generator,
    config: WorldConfig,
    first_instance: int,
) -> int:
    """Static instances of movable classes: parked cars (10) and standing people (30)."""
    instance = first_instance
    taken: list[tuple[float, int]] = []
    attempts = 0
    while len(taken) < config.parked_cars and attempts < 50 * (config.parked_cars + 1):
        attempts += 1
        s, side = rng.uniform(0, loop.length), rng.choice([-1, 1])
        if not loop.is_straight(s) or any(
            t_side == side and abs(s - t) < 6.5 for t, t_side in taken
        ):
            continue
        taken.append((s, side))
        xy, tangent = loop.frame(s, side * cross.PARKING)
        z = float(terrain.height(xy)[0])
        yaw = _heading(tangent) + rng.normal(0, 0.03)
        for vertices, triangles in car_parts(rng.uniform(3.9, 4.8), rng.uniform(1.7, 1.9)):
            builder.add(
                shapes.place(vertices, yaw, [xy[0], xy[1], z]), triangles, 10, instance, 0.6
            )
        instance += 1
    for _ in range(config.standing_people):
        s, side = rng.uniform(0, loop.length), rng.choice([-1, 1])
        xy, _ = loop.frame(s, side * rng.uniform(9.6, 12.0))
        z = float(terrain.height(xy)[0])
        for vertices, triangles in person_parts(rng.uniform(1.6, 1.9)):
            builder.add(
                shapes.place(vertices, rng.uniform(0, 2 * np.pi), [xy[0], xy[1], z]),
                triangles,
                30,
                instance,
                0.35,
            )
        instance += 1
    return instance
