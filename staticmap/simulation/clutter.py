"""Static structure real streets have and clean primitives lack: hedges, glass facades, wires,
thin posts and irregular clutter on the sidewalks and verges.

Each feature draws from its own generator (seeded by the town seed and the feature), so turning
one on leaves the rest of the town as it was.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation import road as cross
from staticmap.simulation import shapes
from staticmap.simulation.config import WorldConfig
from staticmap.simulation.road import RoadLoop
from staticmap.simulation.terrain import Terrain

HEDGE, WIRE, POLE, OTHER_OBJECT, BICYCLE, OTHER_STRUCTURE = 70, 52, 80, 99, 11, 52


def _heading(tangent: np.ndarray) -> float:
    return float(np.arctan2(tangent[1], tangent[0]))


def add_hedges(
    builder: shapes.MeshBuilder,
    loop: RoadLoop,
    terrain: Terrain,
    rng: np.random.Generator,
    share: float,
) -> None:
    """Runs of porous boxes 1-2.5 m high along the verge covering about ``share`` of it."""
    for side in (+1, -1):
        s = rng.uniform(0, 10)
        while share > 0 and s < loop.length:
            run = rng.uniform(3.0, 20.0)
            if loop.is_straight(s) and loop.is_straight(s + run):
                depth = rng.uniform(0.6, 1.3)
                xy, tangent = loop.frame(
                    s + run / 2, side * rng.uniform(12.5 + depth / 2, 14.2 - depth / 2)
                )
                vertices, triangles = shapes.box(run, depth, rng.uniform(1.0, 2.5))
                z = float(terrain.height(xy)[0]) - 0.1
                builder.add(
                    shapes.place(vertices, _heading(tangent), [xy[0], xy[1], z]),
                    triangles,
                    HEDGE,
                    0,
                    float(rng.uniform(0.3, 0.5)),
                    shapes.VEGETATION,
                )
            s += run + run * (1 - share) / share * rng.uniform(0.5, 1.5)


def make_glass(
    builder: shapes.MeshBuilder, buildings: list[int], rng: np.random.Generator, share: float
) -> None:
    for solid in buildings:
        if rng.random() < share:
            builder.set_material(solid, shapes.GLASS)


def add_wires_and_posts(
    builder: shapes.MeshBuilder,
    loop: RoadLoop,
    terrain: Terrain,
    rng: np.random.Generator,
    config: WorldConfig,
) -> None:
    """Overhead wires (across the street or along it) and thin sign posts, both THIN."""
    for k in range(config.wires):
        s, height = rng.uniform(0, loop.length), rng.uniform(5.0, 8.0)
        if k % 2 == 0:  # across the street, kerb to kerb and beyond
            xy, tangent = loop.frame(s, 0.0)
            vertices, triangles = shapes.box(0.04, 2 * cross.SIDEWALK_EDGE, 0.04)
        else:  # along one side, pole to pole
            xy, tangent = loop.frame(s, rng.choice([-1, 1]) * 12.0)
            vertices, triangles = shapes.box(rng.uniform(15.0, 35.0), 0.04, 0.04)
        z = float(terrain.height(xy)[0]) + height
        builder.add(
            shapes.place(vertices, _heading(tangent), [xy[0], xy[1], z]),
            triangles,
            WIRE,
            0,
            0.3,
            shapes.THIN,
        )
    for _ in range(config.thin_poles):
        xy, _ = loop.frame(
            rng.uniform(0, loop.length),
            rng.choice([-1, 1]) * rng.uniform(cross.CURB + 0.3, cross.SIDEWALK_EDGE + 1.5),
        )
        vertices, triangles = shapes.cylinder(
            rng.uniform(0.025, 0.05), rng.uniform(2.0, 3.5), sides=6
        )
        builder.add(
            shapes.place(vertices, 0.0, [xy[0], xy[1], float(terrain.height(xy)[0])]),
            triangles,
            POLE,
            0,
            0.55,
            shapes.THIN,
        )


def _clutter_item(rng: np.random.Generator) -> tuple[list, int]:
    kind = rng.integers(6)
    if kind == 0:
        return [
            shapes.convex_blob(rng, rng.uniform([0.3, 0.3, 0.2], [2.0, 1.5, 1.5]))
        ], OTHER_OBJECT
    if kind == 1:  # rubbish bin, round or square
        if rng.random() < 0.5:
            return [
                shapes.cylinder(rng.uniform(0.25, 0.4), rng.uniform(0.8, 1.2), sides=10)
            ], OTHER_OBJECT
        return [shapes.box(*rng.uniform([0.5, 0.5, 0.9], [1.2, 0.8, 1.3]))], OTHER_OBJECT
    if kind == 2:
        return [shapes.cylinder(rng.uniform(0.06, 0.12), rng.uniform(0.6, 1.1), sides=8)], POLE
    if kind == 3:  # a parked bike: two wheels and a frame
        wheel_v, wheel_t = shapes.box(0.65, 0.05, 0.65)
        frame_v, frame_t = shapes.box(1.0, 0.06, 0.35)
        return [
            (wheel_v + [-0.55, 0, 0], wheel_t),
            (wheel_v + [0.55, 0, 0], wheel_t),
            (frame_v + [0, 0, 0.5], frame_t),
        ], BICYCLE
    if kind == 4:  # bench: seat, back, two legs
        length = rng.uniform(1.2, 2.2)
        seat_v, seat_t = shapes.box(length, 0.45, 0.06)
        back_v, back_t = shapes.box(length, 0.05, 0.45)
        leg_v, leg_t = shapes.box(0.08, 0.45, 0.42)
        return [
            (seat_v + [0, 0, 0.42], seat_t),
            (back_v + [0, -0.2, 0.5], back_t),
            (leg_v + [-length / 2 + 0.1, 0, 0], leg_t),
            (leg_v + [length / 2 - 0.1, 0, 0], leg_t),
        ], OTHER_OBJECT
    return [
        shapes.box(rng.uniform(2.0, 10.0), rng.uniform(0.2, 0.4), rng.uniform(0.4, 0.9))
    ], OTHER_STRUCTURE


def add_clutter(
    builder: shapes.MeshBuilder,
    loop: RoadLoop,
    terrain: Terrain,
    rng: np.random.Generator,
    count: int,
) -> None:
    """``count`` static items on the sidewalks (back half) and verges, at random headings."""
    for _ in range(count):
        parts, semantic = _clutter_item(rng)
        s = rng.uniform(0, loop.length)
        offset = rng.choice([-1, 1]) * rng.uniform(cross.WALKWAY + 0.6, 14.0)
        xy, tangent = loop.frame(s, offset)
        along = rng.random() < 0.7  # most things line up with the street
        yaw = _heading(tangent) + (rng.normal(0, 0.1) if along else rng.uniform(0, 2 * np.pi))
        z = float(terrain.height(xy)[0])
        reflectivity = float(rng.uniform(0.15, 0.7))
        for vertices, triangles in parts:
            builder.add(
                shapes.place(vertices, yaw, [xy[0], xy[1], z]), triangles, semantic, 0, reflectivity
            )
