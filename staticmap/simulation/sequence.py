"""``simulate(config)``: a lazy sequence of ray-cast scans with exact labels and poses."""

from __future__ import annotations

import logging
from functools import cached_property
from pathlib import Path

import numpy as np

from staticmap.datasets.base import ScanSequence
from staticmap.scan import Scan
from staticmap.simulation import agents as traffic
from staticmap.simulation import (
    agents_extra,
    barriers,
    clutter,
    ego_body,
    generic,
    lidar,
    returns,
    scene,
    shapes,
    sweep,
)
from staticmap.simulation.config import SimulationConfig
from staticmap.simulation.ego import EgoMotion
from staticmap.simulation.handheld import WALKING_SPEED, HandheldMotion
from staticmap.simulation.terrain import Terrain
from staticmap.simulation.towns import clear_of_return_passes, make_road

logger = logging.getLogger(__name__)

GROUND_LABELS_REFLECTIVITY = {40: 0.12, 44: 0.14, 48: 0.25, 72: 0.2}
# Each optional feature has its own generator, seeded by (seed, feature): switching one on
# leaves the town, the traffic and the noise of the others as they were.
_HEDGES, _GLASS, _WIRES, _CLUTTER, _STATIC_MOVABLES, _GENERIC, _PULLING, _CROSSING = range(101, 109)
_BARRIERS = 109
_HANDHELD = 110
_SCAN_EFFECTS = 1


class SimulatedSequence(ScanSequence):
    """A closed-loop drive through a seeded town. Frame ``i`` is ray-cast on access (indexing,
    iteration and their checks are the readers' own, ``ScanSequence``)."""

    format = "simulated"

    def __init__(self, config: SimulationConfig):
        self.config = config
        self.path = Path(f"simulated-seed{config.seed}")
        rng = np.random.default_rng(config.seed)
        world = config.world
        self.loop = make_road(
            config.town, world.block_width, world.block_height, world.corner_radius
        )
        self.terrain = Terrain(self.loop, rng, world.relief)
        self._objects = shapes.MeshBuilder()
        buildings = scene.add_buildings(
            self._objects,
            self.loop,
            self.terrain,
            rng,
            config.town.facade_setback,
            config.town.building_gap,
        )
        scene.add_street_furniture(self._objects, self.loop, self.terrain, rng)
        scene.add_verge_clutter(self._objects, self.loop, self.terrain, rng)
        next_instance = scene.add_parked(self._objects, self.loop, self.terrain, rng, world, 1)
        duration = config.frames / config.rate_hz + 1.0
        self.agents = traffic.make_agents(
            rng, config.traffic, self.loop.length, duration, next_instance
        )
        self.agents = clear_of_return_passes(self.agents, config.town)
        handheld = config.carry == "handheld"
        self.ego = EgoMotion(
            self.loop,
            self.terrain,
            rng,
            min(config.speed, WALKING_SPEED) if handheld else config.speed,
            config.standstill,
            duration,
            config.sensor.height,
            config.start_speed,
        )
        if handheld:
            self.ego = HandheldMotion(self.ego, self._feature_rng(_HANDHELD), config.handheld)
        self._add_optional_world(buildings, next_instance + len(self.agents), duration)
        self.timestamps = np.arange(config.frames) / config.rate_hz
        self.poses = np.stack([self.ego.pose(t) for t in self.timestamps])

    def _feature_rng(self, feature: int) -> np.random.Generator:
        return np.random.default_rng([self.config.seed, feature])

    def _add_optional_world(self, buildings: list[int], instance: int, duration: float) -> None:
        world, traffic_config, objects = self.config.world, self.config.traffic, self._objects
        args = (self.loop, self.terrain)
        clutter.add_hedges(objects, *args, self._feature_rng(_HEDGES), world.hedges)
        clutter.make_glass(objects, buildings, self._feature_rng(_GLASS), world.glass_facades)
        clutter.add_wires_and_posts(objects, *args, self._feature_rng(_WIRES), world)
        clutter.add_clutter(objects, *args, self._feature_rng(_CLUTTER), world.clutter)
        barriers.add_lane_barriers(
            objects, *args, self._feature_rng(_BARRIERS), world.lane_barriers
        )
        instance = generic.add_static_movables(
            objects, *args, self._feature_rng(_STATIC_MOVABLES), world, instance
        )
        length = self.loop.length
        for make, feature in (
            (agents_extra.generic_movers, _GENERIC),
            (agents_extra.pulling_out, _PULLING),
        ):
            more = make(self._feature_rng(feature), traffic_config, length, duration, instance)
            self.agents += more
            instance += len(more)
        self.agents += agents_extra.crossing_pedestrians(
            self._feature_rng(_CROSSING), traffic_config, length, duration, instance, self.ego
        )

    @cached_property
    def _caster(self) -> lidar.RayCaster:
        logger.debug("building the ray-casting scene")
        return lidar.RayCaster(
            self.terrain.mesh(margin=self.config.sensor.max_range * 0.9),
            self._objects.build(),
            self._objects.surface(),
        )

    @property
    def has_labels(self) -> bool:
        return True

    def __len__(self) -> int:
        return self.config.frames

    def _agents(self, t: float, centre: np.ndarray) -> tuple:
        return traffic.agents_mesh(
            self.agents,
            self.loop,
            self.terrain,
            t,
            centre,
            self.config.sensor.max_range + 10.0,
            self.config.traffic.stopped_static,
        ).build()

    def _cast_raw(self, t: float, phase: float, directions_sensor: np.ndarray, resolve):
        """Each column from the pose at its own time; returns (hit, origins, world directions, times)."""
        sensor = self.config.sensor
        period = 1.0 / self.config.rate_hz
        times = sweep.column_times(sensor.columns, phase, period)
        rotations, origins = sweep.column_poses(self.ego.pose, t, times, period)
        origins = np.repeat(origins, sensor.beams, axis=0)
        directions = np.einsum(
            "nij,nj->ni", np.repeat(rotations, sensor.beams, axis=0), directions_sensor
        )
        groups = [
            (rows, self._agents(t + mid, origins[rows[0]]))
            for rows, mid in sweep.agent_slices(times, sensor.beams, period)
        ]
        hit = self._caster.cast(origins, directions, groups, resolve)
        return hit, origins, directions, np.repeat(times, sensor.beams)

    def _read(self, index: int) -> Scan:
        sensor, t, pose = self.config.sensor, float(self.timestamps[index]), self.poses[index]
        extra = self.config.returns
        rng = np.random.default_rng([self.config.seed, index])
        phase = rng.uniform(0, 2 * np.pi / sensor.columns)
        directions_sensor = lidar.ray_directions(sensor, phase=phase)
        effects = np.random.default_rng([self.config.seed, index, _SCAN_EFFECTS])
        resolve = returns.static_resolver(extra, effects)
        times = None
        if sensor.sweep == "raw":
            hit, origins, directions, times = self._cast_raw(t, phase, directions_sensor, resolve)
        else:
            directions = directions_sensor @ pose[:3, :3].T
            hit = self._caster.cast(pose[:3, 3], directions, self._agents(t, pose[:3, 3]), resolve)
        if extra.mixed_pixels > 0:
            hit["range"] = returns.mix_edges(
                hit["range"], sensor.columns, extra.mixed_pixels, extra.mixed_pixel_edge, effects
            )
        if extra.self_return_scans > 0:
            ego_body.apply_self_returns(
                hit, directions_sensor, directions, sensor.height, extra, effects
            )
        ranges = hit["range"] + rng.normal(0.0, sensor.range_noise, len(hit["range"]))
        keep = (hit["kind"] > 0) & (ranges > sensor.min_range) & (ranges < sensor.max_range)
        keep &= rng.random(len(keep)) >= sensor.dropout
        ranges, directions_sensor = ranges[keep], directions_sensor[keep]
        labels, reflectivity = hit["labels"][keep], hit["reflectivity"][keep]
        points_sensor = directions_sensor * ranges[:, None]
        ground = hit["kind"][keep] == 1
        if ground.any():
            if times is None:
                world_xy = (points_sensor[ground] @ pose[:3, :3].T + pose[:3, 3])[:, :2]
            else:
                world_xy = (
                    origins[keep][ground] + directions[keep][ground] * ranges[ground, None]
                )[:, :2]
            labels[ground] = self.terrain.ground_label(world_xy)
            reflectivity[ground] = np.vectorize(GROUND_LABELS_REFLECTIVITY.get)(labels[ground])
        remission = lidar.intensity(reflectivity, hit["normals"][keep], directions[keep], rng)
        return Scan(
            points=points_sensor,
            index=index,
            timestamp=t,
            intensity=remission,
            times=None if times is None else times[keep],
            labels=labels,
            pose=pose,
        )


def simulate(config: SimulationConfig | None = None, **overrides) -> SimulatedSequence:
    """A simulated sequence; ``overrides`` are top-level config fields (frames=..., seed=...)."""
    config = (config or SimulationConfig()).model_copy(update=overrides)
    return SimulatedSequence(config)
