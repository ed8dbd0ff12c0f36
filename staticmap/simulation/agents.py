"""Moving agents: cars in the other lanes, walkers on the sidewalks, cyclists on bike lanes.

Each agent follows the road loop at a fixed lateral offset with its own speed profile; some
stop and start again. No agent here uses the ego lane, so traffic never drives through the ego
car (the crossings of ``agents_extra`` enter it only where the ego is not).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from staticmap.simulation import road as cross
from staticmap.simulation import shapes
from staticmap.simulation.config import TrafficConfig
from staticmap.simulation.scene import car_parts, person_parts

MOVING_CAR, MOVING_CYCLIST, MOVING_PERSON, MOVING_OTHER = 252, 253, 254, 259
# The static class of each moving one: car, bicyclist, person, other-vehicle.
STATIC_CLASS = {MOVING_CAR: 10, MOVING_CYCLIST: 31, MOVING_PERSON: 30, MOVING_OTHER: 20}
_DT = 0.02  # integration step of the speed profiles, seconds


@dataclass
class Agent:
    semantic: int
    instance: int
    offset: float  # lateral offset from the centre line
    direction: int  # +1 with the loop's arc length, -1 against it
    start: float  # arc length at t=0
    distance: np.ndarray  # travelled distance sampled every _DT seconds
    parts: list[tuple[np.ndarray, np.ndarray]]
    reflectivity: float
    static_semantic: int = 0  # the class it has while it stands still (stopped_static)
    lateral: np.ndarray | None = None  # offset added over time (pulling out, crossing), every _DT
    heading: float = 0.0  # yaw relative to the direction of travel

    def _step(self, t: float) -> int:
        return max(0, min(int(t / _DT), len(self.distance) - 1))

    def arc_length(self, t: float) -> float:
        return self.start + self.direction * float(self.distance[self._step(t)])

    def offset_at(self, t: float) -> float:
        return self.offset + (0.0 if self.lateral is None else float(self.lateral[self._step(t)]))

    def speed(self, t: float) -> float:
        i = min(self._step(t), len(self.distance) - 2)
        along = self.distance[i + 1] - self.distance[i]
        across = 0.0 if self.lateral is None else self.lateral[i + 1] - self.lateral[i]
        return float(np.hypot(along, across) / _DT)

    def semantic_at(self, t: float, stopped_static: bool) -> int:
        """Its class at ``t``: the static one while it stands (below 0.1 m/s) if asked to."""
        if stopped_static and self.static_semantic and self.speed(t) < 0.1:
            return self.static_semantic
        return self.semantic


def speed_profile(
    rng: np.random.Generator, cruise: float, duration: float, stop_and_go: bool, acceleration: float
) -> np.ndarray:
    """Distance travelled over time: cruise, and for stop-and-go agents, stops of 2-6 s."""
    steps = int(duration / _DT) + 2
    target = np.full(steps, cruise)
    if stop_and_go:
        t = rng.uniform(1.0, 8.0)
        while t < duration:
            stop = rng.uniform(2.0, 6.0)
            target[int(t / _DT) : int((t + stop) / _DT)] = 0.0
            t += stop + rng.uniform(4.0, 12.0)
    return track(target, acceleration)


def track(target: np.ndarray, acceleration: float) -> np.ndarray:
    """Distance travelled (every _DT) by acceleration-limited tracking of a target speed."""
    speed = np.empty(len(target))
    v = target[0]
    for i in range(len(target)):
        v += np.clip(target[i] - v, -acceleration * _DT, acceleration * _DT)
        speed[i] = v
    return np.concatenate([[0.0], np.cumsum(speed[:-1] * _DT)])


def make_agents(
    rng: np.random.Generator,
    config: TrafficConfig,
    loop_length: float,
    duration: float,
    first_instance: int,
) -> list[Agent]:
    agents: list[Agent] = []
    instance = first_instance

    def add(semantic, offset, direction, cruise, acceleration, parts, reflectivity):
        nonlocal instance
        stop_and_go = rng.random() < config.stop_and_go
        distance = speed_profile(rng, cruise, duration, stop_and_go, acceleration)
        # Nobody starts within 40 m of the ego's start (arc length 0): while the ego stands
        # still, KISS-ICP's adaptive threshold is still wide and a passing car drags the
        # estimate along (measured: 0.7 m of drift in the first second). Later encounters stay.
        start = rng.uniform(40.0, loop_length - 40.0)
        agents.append(
            Agent(
                semantic,
                instance,
                offset,
                direction,
                start,
                distance,
                parts,
                reflectivity,
                STATIC_CLASS[semantic],
            )
        )
        instance += 1

    lanes = [(cross.SAME_LANE, 1), (cross.ONCOMING_LANES[0], -1), (cross.ONCOMING_LANES[1], -1)]
    for k in range(config.moving_cars):
        offset, direction = lanes[k % len(lanes)]
        # Speeds from walking pace to 15 m/s; one in five crawls.
        cruise = rng.uniform(1.5, 3.0) if rng.random() < 0.2 else rng.uniform(5.0, 15.0)
        add(
            MOVING_CAR,
            offset,
            direction,
            cruise,
            2.0,
            car_parts(rng.uniform(3.9, 4.9), rng.uniform(1.7, 1.95)),
            0.6,
        )
    for _ in range(config.pedestrians):
        side = rng.choice([-1, 1])
        add(
            MOVING_PERSON,
            side * (cross.WALKWAY + rng.uniform(-0.8, 0.8)),
            rng.choice([-1, 1]),
            rng.uniform(0.8, 1.7),
            1.0,
            person_parts(rng.uniform(1.55, 1.9)),
            0.35,
        )
    for _ in range(config.cyclists):
        side = rng.choice([-1, 1])
        bike_v, bike_t = shapes.box(1.7, 0.5, 1.0)
        rider_v, rider_t = shapes.box(0.5, 0.42, 0.75)
        parts = [(bike_v, bike_t), (rider_v + [-0.1, 0, 1.0], rider_t)]
        add(MOVING_CYCLIST, side * cross.BIKE_LANE, -side, rng.uniform(3.0, 7.0), 1.5, parts, 0.45)
    return agents


def agents_mesh(
    agents: list[Agent],
    loop: cross.RoadLoop,
    terrain,
    t: float,
    centre: np.ndarray,
    radius: float,
    stopped_static: bool = False,
) -> shapes.MeshBuilder:
    """Meshes of the agents within ``radius`` of ``centre`` at time ``t``."""
    builder = shapes.MeshBuilder()
    if not agents:
        return builder
    # One vectorised road and terrain query for all agents: per agent they cost most of a scan.
    xy_all, tangent_all = loop.frame(
        np.array([a.arc_length(t) for a in agents]), np.array([a.offset_at(t) for a in agents])
    )
    near = np.flatnonzero(np.hypot(*(xy_all - centre[:2]).T) <= radius)
    heights = terrain.height(xy_all[near]) if len(near) else np.zeros(0)
    for k, z in zip(near, heights):
        agent, xy, tangent, z = agents[k], xy_all[k], tangent_all[k], float(z)
        yaw = float(np.arctan2(tangent[1], tangent[0])) + (np.pi if agent.direction < 0 else 0.0)
        yaw += agent.heading
        semantic = agent.semantic_at(t, stopped_static)
        for vertices, triangles in agent.parts:
            builder.add(
                shapes.place(vertices, yaw, [xy[0], xy[1], z]),
                triangles,
                semantic,
                agent.instance,
                agent.reflectivity,
            )
    return builder
