"""Free-space and guard settings that follow the sensor and the drive, derived once per build.

The integrator's defaults were tuned on 64-beam scans at 10 Hz (0.4 deg between beams, about 1 m
of travel between scans). A sparse or low-rate drive differs in two measured quantities:

* the beam spacing: the median elevation step between neighbouring returns in one azimuth
  column (HDL-64 0.4 deg, HDL-32 1.33, VLP-16 2.0). The surface between two beams is unseen, so
  each ray's end tolerance grows by ``range_share`` x the spacing (radians) per metre of range
  (``integrator.ground.range_growth``);
* the travel between scans (median step of the poses) and the scan period (the timestamps):
  the guard's window, ``min_hit_scans`` hits over ``min_span`` seconds, is the number of scans
  the sensor takes to travel ``guard_travel`` metres (4 scans at 10 Hz and 10 m/s, as the
  defaults), at least 3, at most the default; ``min_span`` follows as that many scan periods.
  Within ``mos_near_travel`` x the travel of the sensor, MOS flags do not count where the near
  guard finds the place persistent (``integrator.mos_min_range``, integrator/near_guard.py):
  static structure that near is new in every scan to a network that learnt motion from 10 Hz
  drives. At 10 Hz the radius lies inside the crop's.

* how well consecutive scans agree on the ground's height: the robust spread (1.4826 x MAD)
  of the differences between two scans' mean ground heights in shared 0.5 m cells, the cell's
  slope taken out (two scans' beams sample a sloping cell at different places), over a few
  pairs of scans. Pose error in z and pitch and a rough real ground make it 0.8-1.1 cm on the
  nuScenes scenes with their ground-truth poses; the simulator's exact poses 0.2-0.4 cm, hilly
  terrain included (without the slope taken out: 2.3-3.7 cm and 1.5-6.7 cm, which did not tell
  them apart). Below ``min_ground_spread`` the scans agree on the ground to a fraction of a
  voxel, the rays that graze it do not cut into it, and the ground protection
  (``integrator.ground.margin`` and ``band``) only keeps the lowest parts of moving objects:
  both are set to 0 (on simulated seed 31, free space only: DA 45.4 instead of 41.7).

The values go into the effective config (config.yaml); a value the user set in the config is
kept (``DerivedConfig.enabled`` false keeps them all).
"""

from __future__ import annotations

import logging

import numpy as np
from pydantic import BaseModel, Field

from staticmap.integrator.config import IntegratorConfig

logger = logging.getLogger(__name__)

AZIMUTH_BIN_DEG = 0.2  # a column of returns: one firing of every beam at 0.1-0.4 deg resolution
MIN_STEP_DEG = 0.08  # elevation steps below this are one beam's jitter, not two beams


class DerivedConfig(BaseModel):
    enabled: bool = Field(True, description="derive the settings below from the drive")
    range_share: float = Field(
        0.0,
        ge=0.0,
        description="share of the beam spacing (radians) added to each ray's end "
        "tolerance per metre of range (0: the spacing is measured and reported, the "
        "tolerance left alone: larger shares kept a little more static ground and removed "
        "fewer ghosts on nuScenes)",
    )
    guard_travel: float = Field(
        4.0,
        gt=0.0,
        description="metres of sensor travel the guard's hits must span: the "
        "defaults' 5 hits at 10 Hz and 10 m/s",
    )
    mos_near_travel: float = Field(
        1.5,
        ge=0.0,
        description="integrator.mos_min_range in scans' travel: within this many times "
        "the travel between scans of the sensor, MOS flags do not count in places the near "
        "guard finds persistent (on nuScenes' 2 Hz keyframes, 4 m apart, 83 % of the static "
        "points the network flagged were within 5 m); 0 = off",
    )
    samples: int = Field(5, ge=1, description="scans whose beam spacing is measured")
    min_ground_spread: float = Field(
        0.006,
        ge=0.0,
        description="metres: below this spread of the ground's height between "
        "consecutive scans the ground protection is off (margin and band 0); 0 keeps it on",
    )
    ground_pairs: int = Field(
        8, ge=1, description="pairs of consecutive scans whose ground heights are compared"
    )


def beam_spacing(points: np.ndarray) -> float | None:
    """The median elevation step (degrees) between neighbouring returns of one azimuth column,
    or None where there are too few (a non-repetitive pattern has no columns)."""
    points = np.asarray(points, np.float64)
    ranges = np.linalg.norm(points, axis=1)
    points = points[np.isfinite(ranges) & (ranges > 3.0)]
    if len(points) < 100:
        return None
    elevation = np.degrees(np.arctan2(points[:, 2], np.hypot(points[:, 0], points[:, 1])))
    column = np.floor(np.degrees(np.arctan2(points[:, 1], points[:, 0])) / AZIMUTH_BIN_DEG)
    order = np.lexsort((elevation, column))
    elevation, column = elevation[order], column[order]
    steps = np.diff(elevation)
    steps = steps[(column[1:] == column[:-1]) & (steps > MIN_STEP_DEG)]
    return float(np.median(steps)) if len(steps) >= 50 else None


CELL = 0.5  # metres: the cells whose mean ground height two scans compare
SPREAD_RANGE = (3.0, 25.0)  # metres from the sensor: ground points compared (dense, reliable)
MIN_CELL_POINTS = 3  # a scan's ground points in a cell before its mean height is compared
MIN_SLOPE_DET = 1e-4  # m^4: the points' horizontal covariance below which no slope is fit


def _cell_moments(world: np.ndarray) -> dict[int, np.ndarray]:
    """Per 0.5 m cell: the point count and the sums of x, y, z, xx, xy, yy, xz, yz."""
    cells = np.floor(world[:, :2] / CELL).astype(np.int64)
    keys, inverse = np.unique(cells[:, 0] * 1_000_003 + cells[:, 1], return_inverse=True)
    x, y, z = world.T
    moments = np.zeros((len(keys), 9))
    for column, value in enumerate((np.ones_like(x), x, y, z, x * x, x * y, y * y, x * z, y * z)):
        np.add.at(moments[:, column], inverse, value)
    return dict(zip(keys.tolist(), moments))


def _height_difference(a: np.ndarray, b: np.ndarray) -> float | None:
    """Mean ground height of scan a minus scan b in one cell (``_cell_moments`` rows), with the
    cell's slope, fitted to both scans' points, taken out: two scans' beams sample a sloping cell
    at different places, which is terrain, not disagreement. (Where the two scans sample
    disjoint halves of a cell, part of an offset between them passes for slope: the spread
    then reads low. Each scan's own slope, from the one or two beam rings it has in a cell,
    was too noisy to tell the simulator's exact poses from nuScenes'.)"""
    if a[0] < MIN_CELL_POINTS or b[0] < MIN_CELL_POINTS:
        return None
    total = a + b
    mean = total[1:4] / total[0]
    xx, xy, yy = total[4:7] / total[0] - [mean[0] ** 2, mean[0] * mean[1], mean[1] ** 2]
    xz, yz = total[7:9] / total[0] - [mean[0] * mean[2], mean[1] * mean[2]]
    det = xx * yy - xy * xy
    if det < MIN_SLOPE_DET:
        return None  # a line or a spot of points: no slope to take out
    slope = np.array([yy * xz - xy * yz, xx * yz - xy * xz]) / det
    centre_a, centre_b = a[1:4] / a[0], b[1:4] / b[0]
    return float(centre_a[2] - centre_b[2] - slope @ (centre_a[:2] - centre_b[:2]))


def ground_spread(sequence, poses: np.ndarray, ground, pairs: int) -> float | None:
    """The robust spread (m) of the height differences between consecutive scans' ground in
    shared cells, slope taken out (``ground``: a ``GroundSegmenter``); None with too few."""
    if len(sequence) < 2:
        return None
    differences = []
    for k in np.unique(np.linspace(0, len(sequence) - 2, pairs).astype(int)):
        moments = []
        for j in (int(k), int(k) + 1):
            scan = sequence[j]
            on = ground(scan.points)
            ranges = np.linalg.norm(scan.points, axis=1)
            on &= (ranges > SPREAD_RANGE[0]) & (ranges < SPREAD_RANGE[1])
            moments.append(_cell_moments(scan.world_points(poses[j])[on].astype(np.float64)))
        for cell in moments[0].keys() & moments[1].keys():
            difference = _height_difference(moments[0][cell], moments[1][cell])
            if difference is not None:
                differences.append(difference)
    if len(differences) < 100:
        return None
    differences = np.asarray(differences)
    return float(1.4826 * np.median(np.abs(differences - np.median(differences))))


def drive_facts(sequence, poses: np.ndarray, samples: int, ground=None, pairs: int = 8) -> dict:
    """Beam spacing (deg), scan period (s), travel between scans (m) and, with a ground
    segmenter, the ground's spread between scans (m) of the drive."""
    picks = np.unique(np.linspace(0, len(sequence) - 1, min(len(sequence), samples)).astype(int))
    scans = [sequence[int(k)] for k in picks]
    spacings = [beam_spacing(scan.points) for scan in scans]
    spacings = [s for s in spacings if s is not None]
    nearest = [nearest_return(scan) for scan in scans]
    nearest = [r for r in nearest if r is not None]
    steps = np.linalg.norm(np.diff(np.asarray(poses)[:, :3, 3], axis=0), axis=1)
    times = [sequence[int(k)].timestamp for k in (0, len(sequence) - 1)]
    period = (times[1] - times[0]) / max(len(sequence) - 1, 1)
    spread = None if ground is None else ground_spread(sequence, poses, ground, pairs)
    return {
        "beam_spacing_deg": round(float(np.median(spacings)), 3) if spacings else None,
        "scan_period_s": round(period, 4) if period > 0 else None,
        "travel_per_scan_m": round(float(np.median(steps)), 3) if len(steps) else None,
        "ground_spread_m": None if spread is None else round(spread, 4),
        "nearest_return_m": round(min(nearest), 3) if nearest else None,
    }


def nearest_return(scan) -> float | None:
    """The range (m) of the scan's nearest return (the crop's points are gone; None: none)."""
    ranges = np.linalg.norm(np.asarray(scan.points, np.float64), axis=1)
    ranges = ranges[np.isfinite(ranges)]
    return float(ranges.min()) if len(ranges) else None


def derived_integrator(
    config: IntegratorConfig, facts: dict, derived: DerivedConfig, given: set[str]
) -> IntegratorConfig:
    """``config`` with the settings the drive's ``facts`` decide; ``given``: dotted names the
    user set (kept as they are)."""
    if not derived.enabled:
        return config
    ground, guard = config.ground, config.guard
    spacing = facts.get("beam_spacing_deg")
    if spacing and derived.range_share and "ground.range_growth" not in given:
        ground = ground.model_copy(
            update={"range_growth": round(derived.range_share * np.radians(spacing), 5)}
        )
    spread = facts.get("ground_spread_m")
    if spread is not None and spread < derived.min_ground_spread:
        for name in ("margin", "band"):
            if f"ground.{name}" not in given:
                ground = ground.model_copy(update={name: 0.0})
    travel, period = facts.get("travel_per_scan_m"), facts.get("scan_period_s")
    if travel and travel > 0 and "guard.min_hit_scans" not in given:
        default = type(guard)().min_hit_scans
        scans = int(np.clip(np.ceil(derived.guard_travel / travel) + 1, 3, default))
        update = {"min_hit_scans": scans}
        if period and "guard.min_span" not in given:
            update["min_span"] = round(min(guard.min_span, (scans - 1) * period), 3)
        guard = guard.model_copy(update=update)
    update = {"ground": ground, "guard": guard}
    if travel and travel > 0 and "mos_min_range" not in given:
        radius = round(derived.mos_near_travel * travel, 2)
        nearest = facts.get("nearest_return_m")
        # nothing that near (10 Hz: the radius lies inside the crop): no near guard to keep
        update["mos_min_range"] = 0.0 if nearest is not None and radius <= nearest else radius
    result = config.model_copy(update=update)
    logger.info(
        "derived: %s -> guard %d hits over %.2f s, ground margin %.2f m, band %.2f m, "
        "range growth %.4f, near guard within %.2f m",
        facts,
        result.guard.min_hit_scans,
        result.guard.min_span,
        result.ground.margin,
        result.ground.band,
        result.ground.range_growth,
        result.mos_min_range,
    )
    return result


def given_fields(model: BaseModel, prefix: str = "") -> set[str]:
    """Dotted names of the fields set explicitly in ``model`` and its sections."""
    names = set()
    for name in model.model_fields_set:
        value = getattr(model, name)
        names.add(prefix + name)
        if isinstance(value, BaseModel):
            names |= given_fields(value, f"{prefix}{name}.")
    return names
