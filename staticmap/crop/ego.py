"""``ego: auto``: the sensor-frame cells that the ego vehicle's own returns fill.

The car's roof, a mount, the hood and the trunk come back at the same place in the sensor
frame scan after scan, while the world moves past. Over scans spread across the drive, cells
near the sensor (``auto_range``) hit by many of them (``auto_min_share``, ``auto_min_scans``),
from early to late in the drive (``auto_spread``) and above the ground (ground rings repeat in
place on a flat road) are the car's. They are dilated by one cell (a return's place jitters
with the beam's azimuth) and cropped from every scan (``crop.view.CroppedView``).

A sensor that hardly moves keeps everything in place, its surroundings too. Such a drive is
told by cells far from the sensor (6-30 m, above the ground) that persist as the car's cells
do; then nothing is cropped beyond the box (said at INFO: the box is still cropped).
"""

from __future__ import annotations

import logging

import numpy as np

from staticmap.crop.view import CropConfig, CroppedView, EgoCells

logger = logging.getLogger(__name__)

FAR = (6.0, 30.0)  # metres, horizontal: the ring whose persistence tells a standing sensor
# Share of the far ring's cells persisting that marks a standing sensor: 0.07-0.24 on the
# nuScenes and KITTI-360 drives (facades parallel to the street persist), 1.0 standing.
STANDING_SHARE = 0.5


def ground_height(points: np.ndarray) -> float:
    """The ground's z in the sensor frame: the fullest 0.1 m bin of z below the sensor among
    the points 4-15 m away horizontally (a street's points there are mostly road)."""
    flat = np.hypot(points[:, 0], points[:, 1])
    z = points[(flat > 4.0) & (flat < 15.0) & (points[:, 2] < 0), 2]
    if len(z) < 50:
        return float("nan")
    bins = np.floor(z / 0.1).astype(np.int64)
    values, counts = np.unique(bins, return_counts=True)
    return float((values[np.argmax(counts)] + 0.5) * 0.1)


def _hits(
    scans: list[np.ndarray], low: np.ndarray, shape: np.ndarray, cell: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per cell of the grid: sampled scans that hit it, the first and the last of them."""
    count = np.zeros(tuple(shape), np.int32)
    first = np.full(tuple(shape), len(scans), np.int32)
    last = np.full(tuple(shape), -1, np.int32)
    for k, points in enumerate(scans):
        index = np.floor((points - low) / cell).astype(np.int64)
        index = index[((index >= 0) & (index < shape)).all(axis=1)]
        flat = np.unique(np.ravel_multi_index(index.T, tuple(shape)))
        count.flat[flat] += 1
        first.flat[flat] = np.minimum(first.flat[flat], k)
        last.flat[flat] = k
    return count, first, last


def _persistent(
    scans: list[np.ndarray], low: np.ndarray, high: np.ndarray, config: CropConfig
) -> np.ndarray:
    cell = config.auto_cell
    shape = np.ceil((high - low) / cell).astype(np.int64)
    count, first, last = _hits(scans, low, shape, cell)
    need = max(config.auto_min_scans, int(np.ceil(config.auto_min_share * len(scans))))
    spread = (last - first) >= config.auto_spread * (len(scans) - 1)
    return (count >= need) & spread


def _dilated(grid: np.ndarray) -> np.ndarray:
    """Every cell of the 3x3x3 neighbourhoods of ``grid``'s (padded: nothing wraps around)."""
    for axis in range(3):
        grid = grid | np.roll(grid, 1, axis=axis) | np.roll(grid, -1, axis=axis)
    return grid


def _compact(cells: np.ndarray, low: np.ndarray, config: CropConfig) -> np.ndarray:
    """The connected groups of persistent cells that lie within ``auto_range`` horizontally.

    A wall, a hedge or a row of cars beside the street, parallel to the drive, persists in the
    sensor frame as the car does (KITTI-360: a wall 3.5 m to the left, 7.7 % of the points),
    but it runs on past the car's reach; the car's own surfaces are a compact body around
    the sensor."""
    from scipy import ndimage

    groups, count = ndimage.label(cells, structure=np.ones((3, 3, 3), bool))
    if not count:
        return cells
    index = np.argwhere(cells)
    centre = low[:2] + (index[:, :2] + 0.5) * config.auto_cell
    reach = np.zeros(count + 1)
    np.maximum.at(reach, groups[cells], np.hypot(centre[:, 0], centre[:, 1]))
    compact = reach <= config.auto_range
    compact[0] = False
    return compact[groups]


def _standing(scans: list[np.ndarray], ground: float, config: CropConfig) -> bool:
    """Whether far cells persist in place as ego cells do (the sensor barely moved)."""
    far = [
        p[
            (np.hypot(p[:, 0], p[:, 1]) > FAR[0])
            & (np.hypot(p[:, 0], p[:, 1]) < FAR[1])
            & (p[:, 2] > ground + 0.5)
        ]
        for p in scans
    ]
    low = np.array([-FAR[1], -FAR[1], ground])
    high = np.array([FAR[1], FAR[1], ground + 6.0])
    coarse = config.model_copy(update={"auto_cell": 0.5})
    persistent = _persistent(far, low, high, coarse)
    hit = _hits(far, low, np.ceil((high - low) / 0.5).astype(np.int64), 0.5)[0] > 0
    return bool(persistent.sum() > STANDING_SHARE * max(int(hit.sum()), 1))


def detect_ego_cells(sequence, config: CropConfig) -> EgoCells | None:
    """The ego vehicle's cells of ``sequence`` (None where none is found or the sensor
    barely moves)."""
    count = len(sequence)
    picks = np.unique(np.linspace(0, count - 1, min(count, config.auto_samples)).astype(int))
    if len(picks) < max(4, config.auto_min_scans):
        logger.info("ego auto: %d scans are too few to tell the car's own returns", count)
        return None
    scans = [np.asarray(sequence[int(k)].points, np.float64) for k in picks]
    ground = np.nanmedian([ground_height(p) for p in scans])
    if not np.isfinite(ground):
        ground = -np.inf  # no road seen: no cell is ruled out as ground
    if _standing(scans, ground if np.isfinite(ground) else -3.0, config):
        logger.info(
            "%s: ego auto: the sensor hardly moves (its far surroundings stay in "
            "place), so only the ego box is cropped",
            sequence.path,
        )
        return None
    reach = 2.0 * config.auto_range  # the search reaches twice as far: see _compact
    low = np.array([-reach, -reach, max(ground + config.auto_ground_clearance, -reach)])
    high = np.array([reach, reach, 1.0])
    near = [p[np.einsum("ij,ij->i", p, p) > config.min_range**2] for p in scans]
    cells = _compact(_persistent(near, low, high, config), low, config)
    if not cells.any():
        logger.info("ego auto: no return stays in place in the sensor frame")
        return None
    found = EgoCells(
        _dilated(np.pad(cells, 1)), low - config.auto_cell, config.auto_cell, floor=low[2]
    )
    logger.info(
        "ego auto: %d cells of %.1f m hold the car's own returns (ground at %.2f m)",
        found.count,
        config.auto_cell,
        ground,
    )
    return found


def cropped_view(sequence, config: CropConfig) -> CroppedView:
    """``sequence`` seen through the crop, with the ego cells of ``ego: auto`` found first."""
    cells = detect_ego_cells(sequence, config) if config.ego == "auto" else None
    return CroppedView(sequence, config, cells)
