"""More movers: generic shapes in every place, people crossing the road, cars pulling out.

The crossings pass through the ego lane, so each is checked against the ego's drive and drawn
again (place and timing; after 30 tries it is left out) until the ego is never within reach of
it: nothing moves through the ego car.
"""

from __future__ import annotations

import logging

import numpy as np

from staticmap.simulation import road as cross
from staticmap.simulation.agents import (
    _DT,
    MOVING_CAR,
    MOVING_OTHER,
    MOVING_PERSON,
    STATIC_CLASS,
    Agent,
    speed_profile,
    track,
)
from staticmap.simulation.config import TrafficConfig
from staticmap.simulation.ego import EgoMotion
from staticmap.simulation.generic import LANES, generic_parts
from staticmap.simulation.scene import car_parts, person_parts

logger = logging.getLogger(__name__)
PULL_OUT_DISTANCE = 12.0  # metres of travel over which a car moves from the curb into its lane


def _agent(
    semantic,
    instance,
    offset,
    direction,
    start,
    distance,
    parts,
    reflectivity,
    lateral=None,
    heading=0.0,
) -> Agent:
    return Agent(
        semantic,
        instance,
        offset,
        direction,
        start,
        distance,
        parts,
        reflectivity,
        STATIC_CLASS[semantic],
        lateral,
        heading,
    )


def generic_movers(
    rng: np.random.Generator,
    config: TrafficConfig,
    loop_length: float,
    duration: float,
    instance: int,
) -> list[Agent]:
    """Generic shapes (259) in the lanes (1-12 m/s), parking strips and sidewalks (0.5-4 m/s)."""
    movers = []
    for _ in range(config.generic_movers):
        place = rng.integers(3)
        if place == 0:
            k = rng.integers(len(LANES))
            offset, direction, cruise = LANES[k], (1 if k == 0 else -1), rng.uniform(1.0, 12.0)
        else:
            side = rng.choice([-1, 1])
            offset = side * (
                cross.PARKING
                if place == 1
                else rng.uniform(cross.CURB + 1.3, cross.SIDEWALK_EDGE - 0.5)
            )
            direction, cruise = int(rng.choice([-1, 1])), rng.uniform(0.5, 4.0)
        distance = speed_profile(rng, cruise, duration, rng.random() < config.stop_and_go, 1.5)
        movers.append(
            _agent(
                MOVING_OTHER,
                instance,
                offset,
                direction,
                rng.uniform(40.0, loop_length - 40.0),
                distance,
                generic_parts(rng),
                float(rng.uniform(0.15, 0.8)),
            )
        )
        instance += 1
    return movers


def pulling_out(
    rng: np.random.Generator,
    config: TrafficConfig,
    loop_length: float,
    duration: float,
    instance: int,
) -> list[Agent]:
    """Cars that stand at the curb, then pull out into the outer lane of their side."""
    cars = []
    for _ in range(config.pulling_out):
        side = int(rng.choice([-1, 1]))
        lane = cross.SAME_LANE if side < 0 else cross.ONCOMING_LANES[1]
        target = np.full(int(duration / _DT) + 2, rng.uniform(3.0, 10.0))
        target[: max(1, int(rng.uniform(0.0, 0.6) * duration / _DT))] = 0.0  # parked, then off
        distance = track(target, 2.0)
        blend = 0.5 * (1 + np.cos(np.pi * np.minimum(distance / PULL_OUT_DISTANCE, 1.0)))
        cars.append(
            _agent(
                MOVING_CAR,
                instance,
                lane,
                -side,
                rng.uniform(40.0, loop_length - 40.0),
                distance,
                car_parts(rng.uniform(3.9, 4.9), rng.uniform(1.7, 1.95)),
                0.6,
                lateral=(side * cross.PARKING - lane) * blend,
            )
        )
        instance += 1
    return cars


def _crossing_schedule(rng: np.random.Generator, steps: int) -> np.ndarray:
    """Lateral position every _DT: waits at a kerb, crosses at walking pace, waits, crosses back."""
    side, speed = float(rng.choice([-1, 1])), rng.uniform(0.8, 1.7)
    edge = cross.CURB + 0.8
    lateral, i = np.empty(steps), 0
    position = side * edge
    while i < steps:
        wait = int(rng.uniform(1.0, 8.0) / _DT)
        lateral[i : i + wait] = position
        i += wait
        walk = np.arange(1, int(2 * edge / speed / _DT) + 1) * speed * _DT
        path = position - np.sign(position) * np.minimum(walk, 2 * edge)
        lateral[i : i + len(path)] = path[: max(0, steps - i)]
        i += len(path)
        position = -position
    return lateral


def _clear_of_ego(ego: EgoMotion, loop_length: float, start: float, lateral: np.ndarray) -> bool:
    """True when the ego is never within 4 m (along the road) of a crossing in its lane."""
    in_lane = np.flatnonzero(np.abs(lateral - cross.EGO_LANE) < 1.5)
    if not len(in_lane):
        return True
    ego_arc = ego.arc[np.minimum(np.round(in_lane * _DT / 0.01).astype(int), len(ego.arc) - 1)]
    gap = np.abs((ego_arc - start + loop_length / 2) % loop_length - loop_length / 2)
    return bool(gap.min() > 4.0)


def crossing_pedestrians(
    rng: np.random.Generator,
    config: TrafficConfig,
    loop_length: float,
    duration: float,
    instance: int,
    ego: EgoMotion,
) -> list[Agent]:
    people = []
    steps = int(duration / _DT) + 2
    for _ in range(config.crossing_pedestrians):
        for _attempt in range(30):
            start, lateral = rng.uniform(0, loop_length), _crossing_schedule(rng, steps)
            if _clear_of_ego(ego, loop_length, start, lateral):
                people.append(
                    _agent(
                        MOVING_PERSON,
                        instance,
                        0.0,
                        1,
                        start,
                        np.zeros(steps),
                        person_parts(rng.uniform(1.55, 1.9)),
                        0.35,
                        lateral,
                        np.pi / 2,
                    )
                )
                instance += 1
                break
        else:
            logger.debug("no crossing clear of the ego found: one pedestrian fewer")
    return people
