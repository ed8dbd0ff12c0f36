"""What composition inserts, drawn first, and where it goes, tried many times for that one draw.

``draw_object`` fixes everything that makes the population (kind, mesh, reflectivity, cruise speed,
stops, crossing or along the street); ``place`` puts one draw somewhere: a point of the street it
passes during the drive and, along the street, a lateral offset among those where its footprint
fits there (or, crossing, a start on a line across the trajectory). Retrying only the placement
keeps the placed objects distributed as drawn: fast cars as often as slow persons. A crossing
draw that finds no clear line across (a street without side streets) is placed along it; a draw
that finds no place apart from the objects placed before (a full street) may overlap them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from staticmap.simulation import agents
from staticmap.simulation.composite_objects import KINDS, object_parts
from staticmap.simulation.composite_paths import Mover, Track
from staticmap.simulation.composite_place import Footprint, PathCheck, footprint

OFFSETS = np.arange(-20.0, 20.01, 0.25)  # lateral offsets from the trajectory tried along it


@dataclass
class Draw:
    """One object before it is placed."""

    kind: str
    fields: dict  # Mover's kind, parts, semantics, instance, reflectivity
    shape: Footprint
    distance: np.ndarray  # travelled distance every agents._DT (zeros: standing)
    cruise: float  # m/s (0: standing)
    stop_and_go: bool
    crossing: bool
    flip: float  # standing copies: 0 or pi, and a heading jitter added to the street's


def draw_object(rng: np.random.Generator, config, duration: float, standing: bool) -> Draw:
    """Kind, mesh, reflectivity and motion of one object of ``config.kinds`` (its instance is
    set when it is placed)."""
    kind = str(rng.choice(config.kinds))
    moving, static, (slow, fast), (dim, bright) = KINDS[kind]
    parts = object_parts(kind, rng)
    fields = {
        "kind": kind,
        "parts": parts,
        "moving_semantic": moving,
        "static_semantic": static,
        "instance": 0,
        "reflectivity": float(rng.uniform(dim, bright)),
    }
    steps = int(duration / agents._DT) + 2
    if standing:
        flip = float(rng.normal(0, 0.3) + rng.choice([0, np.pi]))
        return Draw(kind, fields, footprint(parts), np.zeros(steps), 0.0, False, False, flip)
    cruise = float(np.exp(rng.uniform(np.log(slow), np.log(fast))))
    stops = bool(rng.random() < config.stop_and_go)
    distance = agents.speed_profile(rng, cruise, duration, stops, float(rng.uniform(1.0, 3.0)))
    crossing = bool(rng.random() < config.crossing)
    return Draw(kind, fields, footprint(parts), distance, cruise, stops, crossing, 0.0)


def place(
    item: Draw,
    rng: np.random.Generator,
    track: Track,
    check: PathCheck,
    reach: float,
    crossing: bool,
    apart: bool,
) -> Mover | None:
    """One try at placing ``item`` (across the trajectory when ``crossing``, else along the
    street or standing; ``apart``: clear of the objects placed before): a clear mover, or None."""
    s = track.origin + rng.uniform(-reach, track.arc[-2] - track.origin + reach)
    travel = float(item.distance[-1])
    if crossing:
        centre, tangent = track.frame(s, 0.0)
        normal = np.array([-tangent[0, 1], tangent[0, 0]]) * rng.choice([-1, 1])
        start = centre[0] - normal * rng.uniform(0.3, 1.0) * max(travel, 6.0)
        mover = Mover(start_xy=start, direction_xy=normal, distance=item.distance, **item.fields)
        return mover if check.clear(mover, item.shape, apart) else None
    sign = int(rng.choice([-1, 1]))
    xy, tangent = track.frame(np.full(len(OFFSETS), s), OFFSETS)
    yaw = np.arctan2(tangent[:, 1], tangent[:, 0]) + (np.pi if sign < 0 else 0.0)
    free = np.flatnonzero(check.free(xy, yaw + item.flip, item.shape))
    if not len(free):
        return None
    offset = float(OFFSETS[rng.choice(free)] + rng.uniform(-0.125, 0.125))
    if travel == 0:
        at, _ = track.frame(s, offset)
        mover = Mover(
            start_xy=at[0],
            direction_xy=np.zeros(2),
            distance=item.distance,
            yaw0=float(yaw[0] + item.flip),
            **item.fields,
        )
    else:
        start_s = s - sign * rng.uniform(0.0, 1.0) * travel
        mover = Mover(
            start_xy=np.zeros(2),
            direction_xy=np.zeros(2),
            distance=item.distance,
            along=track,
            start_s=start_s,
            offset=offset,
            sign=sign,
            **item.fields,
        )
    return mover if check.clear(mover, item.shape, apart) else None
