"""Generic shapes ("anything can move") and static movables wherever movers go.

A network that has only seen cars, people and cyclists move learns their shapes, and one that
has only seen parked cars at the curb learns the curb. So the same generic primitives (boxes of
0.3-6 m, cylinders, convex blobs, fence segments) come both moving (traffic) and static (here,
label other-vehicle 20), and static cars and people also stand in the lanes. Nothing static is
placed in the ego lane: the ego would drive through it.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation import road as cross
from staticmap.simulation import shapes
from staticmap.simulation.config import WorldConfig
from staticmap.simulation.road import RoadLoop
from staticmap.simulation.scene import car_parts, person_parts
from staticmap.simulation.terrain import Terrain

STATIC_OTHER = 20
# Half the width a thing in a lane may have: the inner oncoming lane (1.6) minus this stays
# clear of the ego car's side (-0.7).
MAX_HALF_WIDTH = 1.25
LANES = (cross.SAME_LANE, cross.ONCOMING_LANES[0], cross.ONCOMING_LANES[1])


def generic_parts(rng: np.random.Generator) -> list[tuple[np.ndarray, np.ndarray]]:
    """One random primitive standing on z=0, at most 6 m long and 2.5 m wide (x along travel)."""
    kind = rng.integers(4)
    if kind == 0:
        length = rng.uniform(0.3, 6.0)
        return [
            shapes.box(
                length, rng.uniform(0.3, min(length, 2 * MAX_HALF_WIDTH)), rng.uniform(0.3, 3.0)
            )
        ]
    if kind == 1:
        radius = rng.uniform(0.15, MAX_HALF_WIDTH)
        return [shapes.cylinder(radius, rng.uniform(0.3, 2.5), sides=int(rng.integers(6, 14)))]
    if kind == 2:
        size = rng.uniform([0.3, 0.3, 0.3], [4.0, 2 * MAX_HALF_WIDTH, 2.5])
        return [shapes.convex_blob(rng, size)]
    # A fence segment: a panel on two feet.
    length, height = rng.uniform(1.5, 4.0), rng.uniform(1.0, 2.2)
    panel_v, panel_t = shapes.box(length, rng.uniform(0.04, 0.12), height - 0.1)
    feet = [
        (shapes.box(0.3, 0.6, 0.1)[0] + [x, 0, 0], shapes.box(0.3, 0.6, 0.1)[1])
        for x in (-length / 2 + 0.15, length / 2 - 0.15)
    ]
    return [(panel_v + [0, 0, 0.1], panel_t), *feet]


def road_offset(rng: np.random.Generator) -> float:
    """A lateral offset in the road that keeps clear of the ego lane (|d - EGO_LANE| < 1.7)."""
    while True:
        offset = rng.uniform(-cross.ROAD_EDGE + 0.5, cross.ROAD_EDGE - 0.5)
        if abs(offset - cross.EGO_LANE) > 1.7:
            return offset


def _place(builder, loop, terrain, rng, parts, semantic, instance, offset, reflectivity, spin=0.05):
    s = rng.uniform(0, loop.length)
    xy, tangent = loop.frame(s, offset)
    yaw = float(np.arctan2(tangent[1], tangent[0])) + rng.normal(0, spin) + rng.choice([0, np.pi])
    z = float(terrain.height(xy)[0])
    for vertices, triangles in parts:
        builder.add(
            shapes.place(vertices, yaw, [xy[0], xy[1], z]),
            triangles,
            semantic,
            instance,
            reflectivity,
        )


def add_static_movables(
    builder: shapes.MeshBuilder,
    loop: RoadLoop,
    terrain: Terrain,
    rng: np.random.Generator,
    config: WorldConfig,
    first_instance: int,
) -> int:
    """Static generic shapes (20) at curbs, on sidewalks and in lanes; cars (10) in the lanes;
    people (30) standing in the road. Returns the next free instance id."""
    instance = first_instance
    for _ in range(config.static_generic):
        place = rng.integers(3)
        if place == 0:
            offset = rng.choice([-1, 1]) * cross.PARKING
        elif place == 1:
            offset = float(rng.choice(LANES))
        else:
            offset = rng.choice([-1, 1]) * rng.uniform(cross.CURB + 1.3, cross.SIDEWALK_EDGE - 0.5)
        _place(
            builder,
            loop,
            terrain,
            rng,
            generic_parts(rng),
            STATIC_OTHER,
            instance,
            offset,
            float(rng.uniform(0.15, 0.8)),
        )
        instance += 1
    for _ in range(config.lane_parked_cars):
        parts = car_parts(rng.uniform(3.9, 4.9), rng.uniform(1.7, 1.95))
        _place(builder, loop, terrain, rng, parts, 10, instance, float(rng.choice(LANES)), 0.6)
        instance += 1
    for _ in range(config.road_people):
        parts = person_parts(rng.uniform(1.55, 1.9))
        _place(builder, loop, terrain, rng, parts, 30, instance, road_offset(rng), 0.35, spin=np.pi)
        instance += 1
    return instance
