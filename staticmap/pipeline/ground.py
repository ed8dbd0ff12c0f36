"""Ground points per scan, in the sensor frame: Patchwork++ (``pypatchworkpp``).

Patchwork++ fits ground planes patch by patch on a concentric zone model around the sensor
(region-wise plane fits, checked for uprightness, elevation and flatness): the field's
ground segmentation for driving scans. It needs the sensor's
height above the ground; ``ground.sensor_height`` None takes it from the scans
(``ego.ground_height``: the fullest bin of z 4-15 m around the sensor), written into the
effective config.
"""

from __future__ import annotations

import logging
import os
from contextlib import contextmanager

import numpy as np
from pydantic import BaseModel, Field

from staticmap.integrator.keys import column_index

logger = logging.getLogger(__name__)


class GroundConfig(BaseModel):
    enabled: bool = Field(
        True,
        description="find ground points per scan: free space clears ground voxels only "
        "from below, with an end tolerance for grazing rays, and MOS needs more evidence on "
        "them (integrator.ground)",
    )
    sensor_height: float | None = Field(
        None,
        gt=0.0,
        description="metres above the ground; None = from the scans (the build "
        "writes the value it found)",
    )
    min_range: float = Field(1.0, ge=0.0, description="metres: Patchwork++'s own minimum range")
    max_range: float = Field(80.0, gt=0.0, description="metres: Patchwork++'s maximum range")
    near_lift: float = Field(
        0.15,
        ge=0.0,
        description="metres: points at most this far above the ground of their "
        "1 m cell (its highest ground point) count as ground for MOS (integrator.ground."
        "mos_margin): the segmenter misses road points beside cars, where MOS bleeds onto the "
        "road",
    )
    under_objects: float = Field(
        0.0,
        ge=0.0,
        description="metres: ground points with a non-ground point this near "
        "horizontally and 0.15-2 m above them are not ground (the lowest points of a car or a "
        "pedestrian that the plane fit took in); 0 = keep every ground point",
    )


@contextmanager
def _quiet_stdout():
    """Patchwork++ prints its initialization to the C++ standard output: keep it out of the
    command's output (a file descriptor swap; Python's own stdout is flushed first)."""
    import sys

    sys.stdout.flush()
    saved = os.dup(1)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), 1)
            yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)


class GroundSegmenter:
    """``ground(points)``: (N,) True for the ground points of one sensor-frame scan;
    ``near_ground(points, ground)``: the other points just above the ground."""

    def __init__(self, config: GroundConfig):
        if config.sensor_height is None:
            raise ValueError("derive the sensor height first (derived_ground)")
        import pypatchworkpp

        params = pypatchworkpp.Parameters()
        params.sensor_height = float(config.sensor_height)
        params.min_range, params.max_range = float(config.min_range), float(config.max_range)
        params.verbose = False
        with _quiet_stdout():
            self._patchwork = pypatchworkpp.patchworkpp(params)
        self.under_objects, self.near_lift = config.under_objects, config.near_lift

    def __call__(self, points: np.ndarray) -> np.ndarray:
        points = np.asarray(points, np.float64)
        ground = np.zeros(len(points), bool)
        if len(points) < 10:
            return ground
        with np.errstate(invalid="ignore"):
            self._patchwork.estimateGround(np.c_[points, np.zeros(len(points))])
        ground[np.asarray(self._patchwork.getGroundIndices(), np.int64)] = True
        if self.under_objects > 0:
            ground &= ~under_objects(points, ground, self.under_objects)
        return ground

    def near_ground(self, points: np.ndarray, ground: np.ndarray) -> np.ndarray:
        return near_ground(points, ground, self.near_lift)


def near_ground(
    points: np.ndarray, ground: np.ndarray, lift: float, cell: float = 1.0
) -> np.ndarray:
    """(N,) True for the non-ground points at most ``lift`` above the highest ground point of
    their column."""
    if lift <= 0 or not np.any(ground):
        return np.zeros(len(points), bool)
    inverse, count = column_index(points, cell)
    top = np.full(count, -np.inf)
    np.maximum.at(top, inverse[ground], np.asarray(points)[ground, 2])
    return ~ground & (np.asarray(points)[:, 2] <= top[inverse] + lift)


def under_objects(points: np.ndarray, ground: np.ndarray, cell: float) -> np.ndarray:
    """(N,) True for the ground points with a non-ground point 0.15-2 m above them in their
    ``cell``-metre column."""
    inverse, count = column_index(points, cell)
    lowest = np.full(count, np.inf)
    others = ~ground
    np.minimum.at(lowest, inverse[others], points[others, 2])
    # an object's lowest point in the column, above this ground point
    above = lowest[inverse] - points[:, 2]
    found = ground & (above > 0.15) & (above < 2.0)
    return found


def derived_ground(config: GroundConfig, sequence, samples: int = 10) -> GroundConfig:
    """``config`` with the sensor height from sample scans (metres above the ground found
    in the sensor frame; 1.73 m, KITTI's, where no ground is found)."""
    if config.sensor_height is not None or not config.enabled:
        return config
    from staticmap.crop.ego import ground_height

    picks = np.unique(np.linspace(0, len(sequence) - 1, min(len(sequence), samples)).astype(int))
    heights = [ground_height(np.asarray(sequence[int(k)].points)) for k in picks]
    height = -float(np.nanmedian(heights)) if np.isfinite(heights).any() else 1.73
    if not height > 0.2:
        logger.warning(
            "%s: the ground found %.2f m from the sensor; assuming 1.73 m",
            getattr(sequence, "path", "sequence"),
            height,
        )
        height = 1.73
    logger.info("ground: sensor %.2f m above the ground", height)
    return config.model_copy(update={"sensor_height": round(height, 3)})
