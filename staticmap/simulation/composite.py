"""Composition: moving objects ray-cast into a real sequence, with exact moving labels.

``CompositedSequence(background, poses, config)`` keeps every real quirk of the background (its
sensor, its vegetation and glass, its own noise) and inserts objects along world-frame paths:
along the background's trajectory in either direction or across it, at random speeds, some
stopping and starting, and standing copies that are identical in every scan (labelled at rest),
so that "inserted" never tells "moving". Each object is drawn first and only its placement is
retried (``composite_draw``, ``composite_place``), so that the placed population is the drawn one
(``draws`` records every draw). Each scan is ray-cast by ``composite_rays``. Real points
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
from staticmap.simulation import shapes
from staticmap.simulation.composite_draw import draw_object, place
from staticmap.simulation.composite_ground import BackgroundGrid
from staticmap.simulation.composite_objects import KINDS
from staticmap.simulation.composite_paths import Mover, Track
from staticmap.simulation.composite_place import PathCheck
from staticmap.simulation.composite_rays import composite_scan, missing_rays
from staticmap.simulation.composite_report import draw_record, warn_unplaced

log = logging.getLogger(__name__)
FIRST_INSTANCE = 1000  # inserted instances start here, above a background's own
STATIC_LABEL = 9
EGO_RETURNS = 3.0  # metres (horizontal): a background's points this near its sensor take no cell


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
    ego_clearance: float = Field(2.0, ge=0)  # metres between an object and the ego, at least
    ego_reach: float = Field(1.5, ge=0)  # metres the ego reaches ahead of and behind its sensor
    place_tries: int = Field(400, ge=1)  # placements tried for one drawn object
    object_gap: float = Field(0.3, ge=0)  # metres between inserted objects, while there is room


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
        counts, world, far = [], [], []
        for index in range(len(background)):
            scan = background[index]
            counts.append(len(scan.points))
            points = scan.points[::4]
            world.append(points @ self.poses[index][:3, :3].T + self.poses[index][:3, 3])
            far.append(np.hypot(points[:, 0], points[:, 1]) >= EGO_RETURNS)
        # The ego's own returns (a roof mount, mirrors) would take cells all along the drive.
        self.grid = BackgroundGrid(np.concatenate(world), structure=np.concatenate(far))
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

    def _draw(self) -> list[Mover]:
        """Draw objects and place each draw (``composite_draw``): a crossing one across the
        trajectory in the first half of its tries, along it in the rest; apart from the objects
        placed before in the first three quarters, overlapping them allowed in the last. A draw
        that fits nowhere is replaced by a new one; what did not fit, or overlaps, is told."""
        config = self.config
        rng = np.random.default_rng([config.seed, 26])
        heading = float(np.arctan2(self.poses[0][1, 0], self.poses[0][0, 0]))
        track = Track(self.poses[:, :2, 3], heading)
        duration = float(self.timestamps[-1]) + 1.0
        check = PathCheck(
            self.grid,
            self.poses,
            self.timestamps,
            config.ego_clearance,
            config.ego_reach,
            config.object_gap,
        )
        movers: list[Mover] = []
        self.draws: list[dict] = []
        for count, standing in ((config.movers, False), (config.standing, True)):
            placed, drawn = 0, 0
            while placed < count and drawn < 3 * count:
                drawn += 1
                item = draw_object(rng, config, duration, standing)
                item.fields["instance"] = FIRST_INSTANCE + len(movers)
                for tries in range(1, config.place_tries + 1):
                    crossing = item.crossing and tries <= config.place_tries // 2
                    apart = tries <= config.place_tries * 3 // 4
                    mover = place(item, rng, track, check, config.reach, crossing, apart)
                    if mover is not None:
                        check.add(mover, item.shape)
                        movers.append(mover)
                        placed += 1
                        break
                self.draws.append(draw_record(item, mover, tries, not apart))
            warn_unplaced(self.background.path, self.draws, placed, count, standing)
        return movers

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
