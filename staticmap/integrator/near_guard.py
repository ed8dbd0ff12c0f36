"""The near guard: MOS flags near the sensor do not count where the place persists.

On drives that travel metres between scans (nuScenes' 2 Hz keyframes: 4 m), static structure
near the sensor is seen from directions tens of degrees apart in consecutive scans, new in every
scan to a network that learnt motion at 10 Hz: on nuscenes_0004 the network's flags within
5 m removed 15.3 k static points (barriers, vegetation) and 1.7 k moving ones that free space
did not. The persistence guard misses them there: its 0.3 m cells are hit by the one or two
scans that passed near, while the scans that saw the place from afar hit it between their
sparse beams. This guard counts the scans that hit coarser cells (1 m by 0.5 m: a far scan's
beams hit the cell, a car moving 5 m between scans does not stay in it), with non-ground points
only (the road under a car must not vouch for it), over the sensor's travel and a change of
viewpoint, as the persistence guard does. A MOS flag on a point within
``integrator.mos_min_range`` of its scan's sensor, in such a cell, does not count; free space
still removes the point. The build derives the range from the travel between scans
(``build.derived.mos_near_travel``); at 10 Hz it lies inside the crop and nothing changes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.integrator.config import NearGuardConfig, PersistenceGuardConfig
from staticmap.integrator.guard import PersistenceGuard


class NearGuard:
    """Coarse hit counts of every scan's non-ground points; ``persistent`` asks of points."""

    def __init__(self, config: NearGuardConfig, folder: Path | str):
        self.guard = PersistenceGuard(
            PersistenceGuardConfig(
                cell_size=config.cell_size,
                cell_height=config.cell_height,
                min_hit_scans=config.min_hit_scans,
                min_hit_ratio=config.min_hit_ratio,
                min_span=0.0,
                min_travel=config.min_travel,
                min_viewpoint_change=config.min_viewpoint_change,
            ),
            folder,
        )

    def add_scan(
        self, world_points: np.ndarray, origin: np.ndarray, timestamp: float, ground: np.ndarray
    ) -> None:
        """One scan's hits: its points not marked ground (or just above it)."""
        self.guard.add_scan(np.asarray(world_points)[~np.asarray(ground, bool)], origin, timestamp)

    def persistent(self, world_points: np.ndarray) -> np.ndarray:
        """Per point: its cell is hit in place by enough scans from changing viewpoints."""
        if len(world_points) == 0:
            return np.zeros(0, bool)
        return self.guard.persistent_cells(self.guard.cell_keys(world_points))
