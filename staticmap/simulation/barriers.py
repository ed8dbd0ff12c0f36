"""Static structure right beside the ego lane: lane-divider barriers, fences, low walls, hedges.

Real streets put static things 1.5-2.5 m from the sensor (jersey barriers between lanes, works
fences, parapets, bushes on a median strip); the simulated cross-section keeps everything static at least 3 m away. On
sparse 2 Hz keyframes such a wall, densely sampled beside the car and seen only at a grazing
angle from the scans before, is what the network flagged on real nuScenes scenes (issue 26), so
the simulator can draw it: runs of segments along the centre line (between the ego lane and the
oncoming lanes) and along the lane line to the right (between the ego lane and same-direction
traffic), both clear of every lane's traffic.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation import road as cross
from staticmap.simulation import shapes
from staticmap.simulation.road import RoadLoop
from staticmap.simulation.terrain import Terrain

FENCE, OTHER_STRUCTURE, VEGETATION = 51, 52, 70
# Lines a barrier may stand on and the widest barrier each keeps clear of traffic: the centre
# line (ego car's side at -0.7, oncoming cars from +0.65) and the line between the ego lane and
# the same-direction lane (ego's side at -2.5, that lane's cars from -3.75).
LINES = ((0.0, 0.6), ((cross.EGO_LANE + cross.SAME_LANE) / 2 - 0.05, 0.5))


def _segment(rng: np.random.Generator, kind: int, max_width: float):
    """Parts of one segment (x along the line), its length, semantic class and material."""
    if kind == 3:  # a hedge or bushes on a median strip: porous (returns.vegetation_porosity)
        length = rng.uniform(2.0, 6.0)
        hedge = shapes.box(length, rng.uniform(0.3, max_width), rng.uniform(0.6, 2.0))
        return [hedge], length, VEGETATION, shapes.VEGETATION
    if kind == 0:  # jersey barrier: a low block in 2-4 m pieces
        length = rng.uniform(2.0, 4.0)
        width = rng.uniform(0.35, max_width)
        return (
            [shapes.box(length, width, rng.uniform(0.6, 1.1))],
            length,
            OTHER_STRUCTURE,
            shapes.SOLID,
        )
    if kind == 1:  # works fence: a thin panel on two feet
        length, height = rng.uniform(2.0, 3.5), rng.uniform(1.0, 2.0)
        panel = shapes.box(length, rng.uniform(0.03, 0.08), height)
        foot = shapes.box(0.4, min(0.5, max_width), 0.12)
        feet = [(foot[0] + [x, 0, 0], foot[1]) for x in (-length / 2 + 0.2, length / 2 - 0.2)]
        return [panel, *feet], length, FENCE, shapes.SOLID
    # a low wall or parapet: long pieces
    length = rng.uniform(4.0, 10.0)
    width = rng.uniform(0.15, min(0.4, max_width))
    return [shapes.box(length, width, rng.uniform(0.5, 1.6))], length, OTHER_STRUCTURE, shapes.SOLID


def add_lane_barriers(
    builder: shapes.MeshBuilder,
    loop: RoadLoop,
    terrain: Terrain,
    rng: np.random.Generator,
    runs: int,
) -> None:
    """``runs`` runs of 6-40 m of one kind of barrier on a line beside the ego lane, on straight
    stretches (a barrier through a turn would cut across lanes)."""
    for _ in range(runs):
        offset, max_width = LINES[int(rng.integers(len(LINES)))]
        kind = int(rng.integers(4))
        start, run = rng.uniform(0, loop.length), rng.uniform(6.0, 40.0)
        s = start
        while s < start + run:
            parts, length, semantic, material = _segment(rng, kind, max_width)
            centre = (s + length / 2) % loop.length
            if loop.is_straight(centre) and loop.is_straight((s + length) % loop.length):
                xy, tangent = loop.frame(centre, offset)
                yaw = float(np.arctan2(tangent[1], tangent[0]))
                z = float(terrain.height(xy)[0]) - 0.05  # no gap under it on a slope
                reflectivity = float(rng.uniform(0.2, 0.7))
                for vertices, triangles in parts:
                    placed = shapes.place(vertices, yaw, [xy[0], xy[1], z])
                    builder.add(placed, triangles, semantic, 0, reflectivity, material)
            s += length + (rng.uniform(0.0, 0.3) if kind < 2 else 0.0)
