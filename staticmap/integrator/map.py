"""VoxelMapIntegrator: points in hashed voxels with MOS and free-space evidence."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Iterator

import numpy as np

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.keys import voxel_keys
from staticmap.integrator.store import PointStore
from staticmap.integrator.voxels import VoxelIndex

logger = logging.getLogger(__name__)


@dataclass
class MapResult:
    """The raw map (every kept point) and which of its points are judged moving."""

    points: np.ndarray  # (M, 3) float32 world
    intensity: np.ndarray  # (M,) float32
    moving: np.ndarray  # (M,) bool: left out of the static map
    moving_gt: np.ndarray  # (M,) bool ground truth (all False without labels)
    void: np.ndarray  # (M,) bool: the point's voxel is seen free (a free-space conflict)
    voxels: int

    @property
    def static(self) -> np.ndarray:
        return ~self.moving


class VoxelMapIntegrator:
    """Accumulate scans in the world frame; per-scan data needed later goes to ``work_dir``."""

    def __init__(self, config: IntegratorConfig, work_dir: str | Path, mos_threshold: float = 0.0):
        self.config = config
        self.work_dir = Path(work_dir)
        self.work_dir.mkdir(parents=True, exist_ok=True)
        self.mos_threshold = mos_threshold  # log-odds above which a point is moving
        self.index = VoxelIndex()
        self.point_count = np.zeros(0, np.int32)  # points stored per voxel
        self.mos_sum = np.zeros(0, np.float32)  # moving log-odds summed per voxel
        self.store = PointStore()
        self.scans: list[int] = []
        self.void: np.ndarray | None = None

    def add_scan(self, index: int, world_points: np.ndarray, origin: np.ndarray,
                 log_odds: np.ndarray, intensity: np.ndarray | None = None,
                 moving_gt: np.ndarray | None = None) -> None:
        n = len(world_points)
        ids = self.index.insert(voxel_keys(world_points, self.config.voxel_size))
        self._grow(len(self.index))
        kept = self._under_cap(ids)
        np.add.at(self.mos_sum, ids, np.clip(log_odds, -20, 20))
        intensity = np.zeros(n, np.float32) if intensity is None else intensity
        moving_gt = np.zeros(n, bool) if moving_gt is None else moving_gt
        self.store.append(xyz=world_points[kept], intensity=intensity[kept], voxel=ids[kept],
                          log_odds=log_odds[kept], scan=np.full(kept.sum(), index),
                          point=np.flatnonzero(kept), moving_gt=moving_gt[kept])
        np.savez(self._scan_file(index), points=world_points.astype(np.float32), voxel=ids,
                 origin=np.asarray(origin, np.float64), log_odds=log_odds.astype(np.float32),
                 moving_gt=moving_gt)
        self.scans.append(index)

    def _grow(self, size: int) -> None:
        extra = size - len(self.point_count)
        if extra > 0:
            self.point_count = np.concatenate([self.point_count, np.zeros(extra, np.int32)])
            self.mos_sum = np.concatenate([self.mos_sum, np.zeros(extra, np.float32)])

    def _under_cap(self, ids: np.ndarray) -> np.ndarray:
        """Which points fit under the per-voxel cap (first come, first kept), and count them."""
        cap = self.config.max_points_per_voxel
        if cap == 0:
            np.add.at(self.point_count, ids, 1)
            return np.ones(len(ids), bool)
        order = np.argsort(ids, kind="stable")
        sorted_ids = ids[order]
        group_start = np.r_[0, np.flatnonzero(np.diff(sorted_ids)) + 1]
        rank = np.arange(len(ids)) - np.repeat(group_start, np.diff(np.r_[group_start, len(ids)]))
        kept = np.empty(len(ids), bool)
        kept[order] = self.point_count[sorted_ids] + rank < cap
        np.add.at(self.point_count, ids[kept], 1)
        return kept

    def _scan_file(self, index: int) -> Path:
        return self.work_dir / f"scan_{index:06d}.npz"

    def scan_data(self) -> Iterator[tuple[int, dict]]:
        """Per-scan data saved by ``add_scan``: points, voxel, origin, log_odds, moving_gt."""
        for index in self.scans:
            with np.load(self._scan_file(index)) as data:
                yield index, {name: data[name] for name in data.files}

    def integrate_free_space(self, progress=None) -> np.ndarray:
        """Cast every scan's rays; returns (and keeps) the per-voxel 'seen free' flags."""
        keys = self.index.keys_by_id()
        space = FreeSpace(keys, self.config)
        for _index, data in self.scan_data():
            space.add_scan(data["origin"], data["points"], keys[data["voxel"]])
            if progress is not None:
                progress.update(1)
        self.void = space.void()
        logger.info("free space: %d of %d voxels seen through", int(self.void.sum()), len(self.void))
        return self.void

    def moving_points(self, log_odds: np.ndarray, voxel: np.ndarray) -> np.ndarray:
        """The decision for points with these log-odds in these voxels."""
        moving = np.zeros(len(voxel), bool)
        if self.config.use_mos:
            moving |= log_odds > self.mos_threshold
        if self.config.use_free_space and self.void is not None:
            moving |= self.void[voxel]
        return moving

    def result(self) -> MapResult:
        voxel = self.store.column("voxel")
        void = np.zeros(len(voxel), bool) if self.void is None else self.void[voxel]
        return MapResult(points=self.store.column("xyz"), intensity=self.store.column("intensity"),
                         moving=self.moving_points(self.store.column("log_odds"), voxel),
                         moving_gt=self.store.column("moving_gt"), void=void,
                         voxels=len(self.index))

    def scan_labels(self) -> Iterator[tuple[int, np.ndarray]]:
        """(scan index, moving flag of every point of the scan), for the per-scan .label files."""
        for index, data in self.scan_data():
            yield index, self.moving_points(data["log_odds"], data["voxel"])
