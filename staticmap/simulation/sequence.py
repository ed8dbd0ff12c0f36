"""``simulate(config)``: a lazy sequence of ray-cast scans with exact labels and poses."""

from __future__ import annotations

import logging
from functools import cached_property
from pathlib import Path
from typing import Iterator

import numpy as np

from staticmap.scan import Scan
from staticmap.simulation import agents as traffic
from staticmap.simulation import lidar, scene, shapes
from staticmap.simulation.config import SimulationConfig
from staticmap.simulation.ego import EgoMotion
from staticmap.simulation.road import RoadLoop
from staticmap.simulation.terrain import Terrain

logger = logging.getLogger(__name__)

GROUND_LABELS_REFLECTIVITY = {40: 0.12, 44: 0.14, 48: 0.25, 72: 0.2}


class SimulatedSequence:
    """A closed-loop drive through a seeded town. Frame ``i`` is ray-cast on access."""

    format = "simulated"

    def __init__(self, config: SimulationConfig):
        self.config = config
        self.path = Path(f"simulated-seed{config.seed}")
        rng = np.random.default_rng(config.seed)
        world = config.world
        self.loop = RoadLoop(world.block_width, world.block_height, world.corner_radius)
        self.terrain = Terrain(self.loop, rng, world.relief)
        self._objects = shapes.MeshBuilder()
        scene.add_buildings(self._objects, self.loop, self.terrain, rng)
        scene.add_street_furniture(self._objects, self.loop, self.terrain, rng)
        scene.add_verge_clutter(self._objects, self.loop, self.terrain, rng)
        next_instance = scene.add_parked(self._objects, self.loop, self.terrain, rng, world, 1)
        duration = config.frames / config.rate_hz + 1.0
        self.agents = traffic.make_agents(rng, config.traffic, self.loop.length, duration, next_instance)
        self.ego = EgoMotion(self.loop, self.terrain, rng, config.speed, config.standstill,
                             duration, config.sensor.height)
        self.timestamps = np.arange(config.frames) / config.rate_hz
        self.poses = np.stack([self.ego.pose(t) for t in self.timestamps])

    @cached_property
    def _caster(self) -> lidar.RayCaster:
        logger.debug("building the ray-casting scene")
        return lidar.RayCaster(self.terrain.mesh(margin=self.config.sensor.max_range * 0.9),
                               self._objects.build())

    @property
    def has_labels(self) -> bool:
        return True

    def __len__(self) -> int:
        return self.config.frames

    def __iter__(self) -> Iterator[Scan]:
        for index in range(len(self)):
            yield self[index]

    def __getitem__(self, index: int) -> Scan:
        if not -len(self) <= index < len(self):
            raise IndexError(f"frame {index} out of range for {len(self)} frames")
        index = index % len(self)
        sensor, t, pose = self.config.sensor, float(self.timestamps[index]), self.poses[index]
        rng = np.random.default_rng([self.config.seed, index])
        directions_sensor = lidar.ray_directions(sensor, phase=rng.uniform(0, 2 * np.pi / sensor.columns))
        directions = directions_sensor @ pose[:3, :3].T
        moving = traffic.agents_mesh(self.agents, self.loop, self.terrain, t, pose[:3, 3],
                                     sensor.max_range + 10.0).build()
        hit = self._caster.cast(pose[:3, 3], directions, moving)
        ranges = hit["range"] + rng.normal(0.0, sensor.range_noise, len(hit["range"]))
        keep = (hit["kind"] > 0) & (ranges > sensor.min_range) & (ranges < sensor.max_range)
        keep &= rng.random(len(keep)) >= sensor.dropout
        ranges, directions_sensor = ranges[keep], directions_sensor[keep]
        labels, reflectivity = hit["labels"][keep], hit["reflectivity"][keep]
        points_sensor = directions_sensor * ranges[:, None]
        ground = hit["kind"][keep] == 1
        if ground.any():
            world_xy = (points_sensor[ground] @ pose[:3, :3].T + pose[:3, 3])[:, :2]
            labels[ground] = self.terrain.ground_label(world_xy)
            reflectivity[ground] = np.vectorize(GROUND_LABELS_REFLECTIVITY.get)(labels[ground])
        remission = lidar.intensity(reflectivity, hit["normals"][keep], directions[keep], rng)
        return Scan(points=points_sensor, index=index, timestamp=t, intensity=remission,
                    labels=labels, pose=pose)


def simulate(config: SimulationConfig | None = None, **overrides) -> SimulatedSequence:
    """A simulated sequence; ``overrides`` are top-level config fields (frames=..., seed=...)."""
    config = (config or SimulationConfig()).model_copy(update=overrides)
    return SimulatedSequence(config)
