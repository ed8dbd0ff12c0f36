"""Composition: moving objects ray-cast into a real sequence, with exact moving labels.

``CompositedSequence(background, poses, config)`` keeps every real quirk of the background (its
sensor, its vegetation and glass, its own noise) and inserts objects along world-frame paths:
along the background's trajectory in either direction or across it, at random speeds, some
stopping and starting, and standing copies that are identical in every scan (labelled at rest),
so that "inserted" never tells "moving". Each scan is ray-cast by ``composite_rays``. Real points
keep their labels; a background without labels is taken as static (9), optionally ignored (0)
beyond ``ignore_beyond`` metres, where real movers may drive unlabelled.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from pydantic import BaseModel, Field

from staticmap.datasets.base import ScanSequence
from staticmap.errors import DataError
from staticmap.scan import Scan
from staticmap.simulation import agents, shapes
from staticmap.simulation.composite_ground import BackgroundGrid
from staticmap.simulation.composite_objects import (
    KINDS,
    Mover,
    Track,
    footprint_radius,
    object_parts,
)
from staticmap.simulation.composite_rays import composite_scan, missing_rays

log = logging.getLogger(__name__)
FIRST_INSTANCE = 1000  # inserted instances start here, above a background's own
STATIC_LABEL = 9
SEEN_RANGE = 40.0  # metres within which an object must stand on ground the background saw


class CompositeConfig(BaseModel):
    seed: int = 0
    movers: int = Field(8, ge=0)
    standing: int = Field(4, ge=0)
    kinds: list[str] = Field(default_factory=lambda: list(KINDS))
    crossing: float = Field(0.3, ge=0, le=1)  # share of movers crossing the trajectory
    stop_and_go: float = Field(0.3, ge=0, le=1)
    reach: float = Field(
        15.0, ge=0
    )  # metres before the first and after the last pose objects are placed
    offset_scale: float = Field(4.0, gt=0)  # mean lateral offset from the trajectory beyond 2.5 m
    range_noise: float = Field(0.02, ge=0)
    dropout: float = Field(0.03, ge=0, le=1)
    beams: int | None = None  # of the background's sensor (for rays without return); None: guessed
    columns: int | None = None  # azimuth steps of a revolution; None: guessed from the point count
    ignore_beyond: float | None = None  # unlabelled backgrounds: label 0 beyond this range
    ego_clearance: float = Field(2.0, ge=0)  # metres between an object and the sensor, at least


def _place(mover: Mover, t: float, ground: BackgroundGrid) -> tuple[np.ndarray, float, float]:
    xy, yaw = mover.pose(t)
    return xy, yaw, float(ground.ground(xy[None])[0])


class CompositedSequence(ScanSequence):
    """A real sequence with objects ray-cast in; frame ``i`` is composed when it is read."""

    format = "composited"

    def __init__(
        self,
        background: ScanSequence,
        poses: np.ndarray | None = None,
        config: CompositeConfig | None = None,
    ):
        self.config = config or CompositeConfig()
        self.background = background
        self.path = Path(f"composited-{Path(str(background.path)).name}-seed{self.config.seed}")
        poses = background.poses if poses is None else np.asarray(poses, np.float64)
        if poses is None:
            raise DataError(
                background.path, "a background needs poses (poses.txt, or staticmap poses)"
            )
        if len(poses) < len(background):
            raise DataError(
                background.path, f"{len(poses)} poses for {len(background)} scans", frame=len(poses)
            )
        unknown = sorted(set(self.config.kinds) - set(KINDS))
        if unknown:
            raise ValueError(f"unknown object kinds {unknown}; known: {', '.join(KINDS)}")
        self.poses = poses[: len(background)]
        self.timestamps = np.asarray(background.timestamps[: len(background)], np.float64)
        self.timestamps = self.timestamps - self.timestamps[0]
        self._labelled = background.has_labels
        counts, world = [], []
        for index in range(len(background)):
            scan = background[index]
            counts.append(len(scan.points))
            world.append(scan.points[::4] @ self.poses[index][:3, :3].T + self.poses[index][:3, 3])
        self.grid = BackgroundGrid(np.concatenate(world))
        median = float(np.median(counts))
        self.beams = self.config.beams or (64 if median > 60000 else 32 if median > 20000 else 16)
        self.columns = self.config.columns or round(median / self.beams / 0.9)
        self.movers = self._draw()
        log.info(
            "%s: %d movers, %d standing objects",
            self.path,
            sum(m.distance[-1] > 0 for m in self.movers),
            sum(m.distance[-1] == 0 for m in self.movers),
        )

    def __len__(self) -> int:
        return len(self.background)

    @property
    def has_labels(self) -> bool:
        return True

    def _clear(self, mover: Mover, radius: float) -> bool:
        """Clear of real structure and of the sensor at every scan time."""
        for t, pose in zip(self.timestamps, self.poses):
            xy, _, _ = _place(mover, float(t), self.grid)
            if np.hypot(*(xy - pose[:2, 3])) < radius + self.config.ego_clearance:
                return False
            distance = np.hypot(*(xy - pose[:2, 3]))
            # Near the sensor its ground must have been seen (not the blind space behind a facade).
            if distance < SEEN_RANGE and not self.grid.is_clear(xy, radius * 0.8):
                return False
            if distance < 80 and not self.grid.is_clear(xy, radius * 0.8, seen=False):
                return False
        return True

    def _draw(self) -> list[Mover]:
        config = self.config
        rng = np.random.default_rng([config.seed, 26])
        heading = float(np.arctan2(self.poses[0][1, 0], self.poses[0][0, 0]))
        track = Track(self.poses[:, :2, 3], heading)
        duration = float(self.timestamps[-1]) + 1.0
        movers: list[Mover] = []
        for count, standing in ((config.movers, False), (config.standing, True)):
            placed, tries = 0, 0
            while placed < count and tries < 60 * count:
                tries += 1
                mover = self._draw_one(rng, track, duration, standing, FIRST_INSTANCE + len(movers))
                if self._clear(mover, footprint_radius(mover.parts)):
                    movers.append(mover)
                    placed += 1
            if placed < count:
                log.warning(
                    "%s: placed %d of %d %s objects (the street is full)",
                    self.background.path,
                    placed,
                    count,
                    "standing" if standing else "moving",
                )
        return movers

    def _draw_one(
        self, rng: np.random.Generator, track: Track, duration: float, standing: bool, instance: int
    ) -> Mover:
        config = self.config
        kind = str(rng.choice(config.kinds))
        moving, static, (slow, fast), (dim, bright) = KINDS[kind]
        parts = object_parts(kind, rng)
        span = track.arc[-2] - track.origin
        s = track.origin + rng.uniform(-config.reach, span + config.reach)
        offset = rng.choice([-1, 1]) * (2.5 + rng.exponential(config.offset_scale))
        steps = int(duration / agents._DT) + 2
        common = {
            "kind": kind,
            "parts": parts,
            "moving_semantic": moving,
            "static_semantic": static,
            "instance": instance,
            "reflectivity": float(rng.uniform(dim, bright)),
        }
        if standing:
            xy, tangent = track.frame(s, offset)
            yaw = (
                float(np.arctan2(tangent[0, 1], tangent[0, 0]))
                + rng.normal(0, 0.3)
                + rng.choice([0, np.pi])
            )
            return Mover(
                start_xy=xy[0],
                direction_xy=np.zeros(2),
                distance=np.zeros(steps),
                yaw0=yaw,
                **common,
            )
        cruise = float(np.exp(rng.uniform(np.log(slow), np.log(fast))))
        distance = agents.speed_profile(
            rng, cruise, duration, rng.random() < config.stop_and_go, float(rng.uniform(1.0, 3.0))
        )
        travel = float(distance[-1])
        if rng.random() < config.crossing:
            centre, tangent = track.frame(s, 0.0)
            normal = np.array([-tangent[0, 1], tangent[0, 0]]) * rng.choice([-1, 1])
            start = centre[0] - normal * rng.uniform(0.3, 1.0) * max(travel, 6.0)
            return Mover(start_xy=start, direction_xy=normal, distance=distance, **common)
        sign = int(rng.choice([-1, 1]))
        start_s = s - sign * rng.uniform(0.0, 1.0) * travel
        return Mover(
            start_xy=np.zeros(2),
            direction_xy=np.zeros(2),
            distance=distance,
            along=track,
            start_s=start_s,
            offset=float(offset),
            sign=sign,
            **common,
        )

    def mesh(self, index: int) -> tuple:
        """Every object at scan ``index``'s time, in its sensor frame (vertices, triangles, labels, reflectivity)."""
        t = float(self.timestamps[index])
        to_sensor = np.linalg.inv(self.poses[index])
        builder = shapes.MeshBuilder()
        for mover in self.movers:
            xy, yaw, z = _place(mover, t, self.grid)
            for vertices, triangles in mover.parts:
                world = shapes.place(vertices, yaw, [xy[0], xy[1], z])
                builder.add(
                    world @ to_sensor[:3, :3].T + to_sensor[:3, 3],
                    triangles,
                    mover.semantic(t),
                    mover.instance,
                    mover.reflectivity,
                )
        return builder.build()

    def _read(self, index: int) -> Scan:
        scan = self.background[index]
        config = self.config
        if self._labelled:
            if scan.labels is None:
                raise DataError(self.background.path, "scan has no labels", frame=index)
            labels = scan.labels
        else:
            labels = np.full(len(scan.points), STATIC_LABEL, np.uint32)
            if config.ignore_beyond is not None:
                labels[np.linalg.norm(scan.points, axis=1) > config.ignore_beyond] = 0
        intensity = (
            np.zeros(len(scan.points), np.float32) if scan.intensity is None else scan.intensity
        )
        rng = np.random.default_rng([config.seed, index, 1])
        result = composite_scan(
            scan.points,
            intensity,
            labels,
            self.mesh(index),
            rng,
            missing_rays(scan.points, self.beams, self.columns),
            config.range_noise,
            config.dropout,
        )
        return Scan(
            points=result.points,
            index=index,
            timestamp=float(self.timestamps[index]),
            intensity=result.intensity,
            labels=result.labels,
            pose=self.poses[index],
            source=scan.source,
        )
