"""KISS-ICP odometry over a sequence, keeping scan points one-to-one with later stages.

The range mask
--------------
kiss-icp crops every frame by range *after* deskewing, so the frame it returns has fewer
points than the scan and no index map back. staticmap applies one shared range mask itself,
before kiss-icp, on the raw sensor-frame points::

    mask = isfinite(points).all(1) & (min_range < |p|) & (|p| < max_range)

(``range_mask``). Every later stage (MOS, map integrator) uses the same mask, so point ``k``
of the odometry output is point ``flatnonzero(mask)[k]`` of the scan. The masked points are
deskewed with kiss-icp's own C++ preprocessor (no crop) and handed to kiss-icp with its
cropping disabled, so kiss-icp sees exactly these points.

Bad input
---------
- fewer than ``min_points`` points in range: ICP is skipped and the pose is the
  constant-velocity prediction (status ``degenerate``);
- a time gap of more than ``max_gap`` typical scan periods (dropped scans): the
  constant-velocity prediction is extrapolated over the gap before ICP, and the scan gets
  status ``jump``;
- a step longer than ``max_step`` metres or an ICP result far from the prediction: a warning,
  status ``jump``. The pose graph gives the increment into a ``jump`` scan a weak noise model.
  (A jump in place without a time gap that ICP does not notice cannot be seen here.)
- a registration that stopped before it converged (one more ICP iteration from its result
  still moves it, ``staticmap.poses.convergence``): a warning, status ``unconverged`` unless
  another status was given (``OdometryFrame.converged`` says it either way);
- each scan's fit at its pose against the scans before it (``staticmap.poses.fit_quality``):
  the drive's poorly fitting and weakly constrained scans are named in one warning at the end.
- per-point times that are constant, non-finite or absent: no deskewing for that scan (kiss-icp
  aborts the process on constant times), with one warning per sequence.

A drive that starts slowly (first step under ``slow_step``) has the poses of its first
``start_distance`` metres refined point-to-plane (``staticmap.poses.start``): at a standstill
start, point-to-point ICP slips on the road's rings.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from staticmap.poses.checked_registration import CheckedRegistration
from staticmap.poses.fit_quality import ScanQuality
from staticmap.poses.odometry_config import OdometryConfig, kiss_config
from staticmap.scan import Scan

log = logging.getLogger(__name__)

# Points are kept strictly inside (min_range, max_range) with this margin (metres).
_MARGIN = 1e-6


def range_mask(points: np.ndarray, min_range: float, max_range: float) -> np.ndarray:
    """The shared range mask (N,) of raw sensor-frame points: finite and inside the range."""
    points = np.asarray(points)
    ranges = np.linalg.norm(points, axis=1)
    finite = np.isfinite(points).all(axis=1)
    with np.errstate(invalid="ignore"):
        return finite & (ranges > min_range + _MARGIN) & (ranges < max_range - _MARGIN)


def usable_times(scan: Scan) -> bool:
    """True when the scan's per-point times can drive deskewing (finite, not constant)."""
    times = scan.times
    if times is None or len(times) == 0 or not np.isfinite(times).all():
        return False
    return float(times.max() - times.min()) > 1e-9


class _PassThrough:
    """Stands in for kiss-icp's preprocessor: the points arrive masked and deskewed."""

    @staticmethod
    def preprocess(
        frame: np.ndarray, timestamps: np.ndarray, relative_motion: np.ndarray
    ) -> np.ndarray:
        return frame


@dataclass
class OdometryFrame:
    """One registered scan: its pose, the range mask and the deskewed points it kept."""

    index: int
    pose: np.ndarray
    mask: np.ndarray
    points: np.ndarray
    status: str = "ok"
    fit: float = float(
        "nan"
    )  # share of its points near the previous scan's (staticmap.poses.seeds)
    reseeded: bool = False  # registered from a seed, not from the constant-velocity prediction
    quality: ScanQuality = field(default_factory=ScanQuality)  # fit to the map so far
    converged: bool = True  # kiss-icp's ICP settled (staticmap.poses.convergence)


class Odometry:
    """KISS-ICP with the shared range mask, deskewing and the bad-input policy above."""

    def __init__(self, config: OdometryConfig):
        from kiss_icp.kiss_icp import KissICP
        from kiss_icp.preprocess import Preprocessor

        self.config = config
        self.kiss = KissICP(kiss_config(config))
        # Deskew without cropping; kiss-icp's own preprocessor becomes a pass-through.
        self._deskewer = Preprocessor(np.inf, 0.0, True, config.max_num_threads)
        self.kiss.preprocessor = _PassThrough()
        self._warned_times = False
        self._frames = 0
        self._stamps: list[float] = []
        self._steps: list[float] = []
        self._checked = CheckedRegistration(self.kiss, config)

    @property
    def quality(self) -> ScanQuality:
        """The last registered scan's fit to the map so far."""
        return self._checked.quality

    @property
    def start_refined(self) -> int:
        """Scans whose pose the slow start refined point-to-plane (``staticmap.poses.start``)."""
        return self._checked.start.refined

    def register(self, scan: Scan) -> OdometryFrame:
        """Register one scan; returns its pose (sensor to odometry world) and kept points."""
        cfg = self.config
        mask = range_mask(scan.points, cfg.min_range, cfg.max_range)
        points = scan.points[mask].astype(np.float64)
        first = self._frames == 0
        self._frames += 1
        if len(points) < cfg.min_points:
            log.warning(
                "%s frame %d: %d points in range (< %d): constant-velocity prediction",
                scan.source or "sequence",
                scan.index,
                len(points),
                cfg.min_points,
            )
            kiss = self.kiss
            kiss.last_pose = kiss.last_pose @ (np.eye(4) if first else kiss.last_delta)
            return OdometryFrame(
                scan.index, kiss.last_pose.copy(), mask, points.astype(np.float32), "degenerate"
            )
        if cfg.deskew and scan.times is not None and not first:
            if usable_times(scan):
                points = self._deskewer.preprocess(points, scan.times[mask], self.kiss.last_delta)
            elif not self._warned_times:
                self._warned_times = True
                log.warning(
                    "%s frame %d: per-point times are constant or invalid: not deskewing such scans",
                    scan.source or "sequence",
                    scan.index,
                )
        gap = self._time_gap(scan)
        if gap > 1.0:
            log.warning(
                "%s frame %d: sudden jump (%.1f scan periods since the last scan): "
                "extrapolating the motion over the gap",
                scan.source or "sequence",
                scan.index,
                gap,
            )
            steps = max(int(round(gap)), 1)
            self.kiss.last_delta = np.linalg.matrix_power(self.kiss.last_delta, steps)
        previous = self.kiss.last_pose.copy()
        prediction = previous @ self.kiss.last_delta
        pose, fit, reseeded, converged = self._checked.register(points)
        step = float(np.linalg.norm((np.linalg.inv(previous) @ pose)[:3, 3]))
        deviation = float(np.linalg.norm((np.linalg.inv(prediction) @ pose)[:3, 3]))
        status = "jump" if gap > 1.0 else "ok"
        where = scan.source or "sequence"
        if reseeded:
            log.info(
                "%s frame %d: registered from a seed (%.0f %% of its points fit the "
                "previous scan; step %.1f m)",
                where,
                scan.index,
                100 * fit,
                step,
            )
        # A step is a jump against the drive's own pace: keyframes a second apart at speed
        # move 10 m every scan.
        usual_step = float(np.median(self._steps[-20:])) if self._steps else 0.0
        self._steps.append(step)
        limit = max(cfg.max_step, 2.5 * usual_step)
        if not first and (step > limit or deviation > cfg.max_deviation) and not reseeded:
            status = "jump"
            log.warning(
                "%s frame %d: sudden jump (step %.1f m, %.1f m off the prediction)",
                where,
                scan.index,
                step,
                deviation,
            )
        if not first and fit < cfg.min_fit:
            status = "poor"
            log.warning(
                "%s frame %d: registration fits poorly (%.0f %% of its points near the "
                "previous scan's): its pose may be wrong",
                where,
                scan.index,
                100 * fit,
            )
        if not converged:
            status = "unconverged" if status == "ok" else status
            log.warning(
                "%s frame %d: registration did not converge: its pose may be wrong",
                where,
                scan.index,
            )
        return OdometryFrame(
            scan.index,
            pose,
            mask,
            points.astype(np.float32),
            status,
            fit,
            reseeded,
            self.quality,
            converged,
        )

    def _time_gap(self, scan: Scan) -> float:
        """Scan periods since the previous scan when more than ``max_gap``, else 0."""
        stamps = self._stamps
        stamps.append(float(scan.timestamp))
        if len(stamps) < 3:
            return 0.0
        periods = np.diff(stamps[-11:-1])
        periods = periods[periods > 0]
        if len(periods) == 0:
            return 0.0
        ratio = (stamps[-1] - stamps[-2]) / float(np.median(periods))
        return ratio if ratio > self.config.max_gap else 0.0
