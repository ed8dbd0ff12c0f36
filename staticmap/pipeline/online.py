"""OnlineMapper: a static map that grows scan by scan, at a cost per scan set by the window
and the area near the sensor.

Per ``add``: the sensor-frame crop (min range and the car's box), the pose (KISS-ICP through
``poses.odometry.Odometry``, or the one given), the causal MambaMOS labels
(``labelers.causal.CausalLabels``: the window that ends at this scan, every ``stride``-th scan,
predicted in a thread beside the caller with ``online.background``), the voxel map
(``VoxelMapIntegrator.add_scan`` without labels, then ``set_log_odds`` when its window is
in: the build's path with its labeler process) and one cast of its rays
(``integrator.local_space``). The maps are
the integrator's decision at that moment (``static_map``, ``raw_map``); ``save`` writes a
build's files. ``close`` settles the last scans' labels and, with ``online.final_pass``, integrates every
scan again with the settings the build derives from the whole drive and, for odometry poses,
the poses refined against the scans on both sides (``online_close``), then casts every scan
into the finished map: the batch decision for these poses and labels. Loop closures are not
run.
"""

from __future__ import annotations

import logging
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from mambamos.labels import is_moving
from staticmap.blas import OneBlasThread
from staticmap.crop.view import crop_mask
from staticmap.errors import DataError
from staticmap.integrator import VoxelMapIntegrator
from staticmap.integrator.local_space import LocalFreeSpace
from staticmap.kept_points import KeptPoints
from staticmap.labelers import logit, make_labeler
from staticmap.labelers.causal import CausalLabels
from staticmap.labelers.preflight import check_labeler
from staticmap.local_frame import check_in_grid, local_origin
from staticmap.pipeline.ground import derived_ground
from staticmap.pipeline.online_close import FullIntensity, settle_drive
from staticmap.pipeline.online_config import OnlineConfig
from staticmap.pipeline.online_input import (
    checked_column,
    checked_points,
    checked_pose,
    checked_time,
)
from staticmap.pipeline.online_network import WindowProcess
from staticmap.pipeline.online_sensor import (
    SensorProcess,
    SensorResult,
    SensorSide,
    sensor_side,
)
from staticmap.scan import Scan

logger = logging.getLogger(__name__)


@dataclass
class ScanResult:
    """What ``add`` returns: the scan's pose (input frame), and the moving flags (one per
    input point; cropped points False) of every scan whose labels were settled by this call,
    by scan index (``moving``: this scan's, None while it waits for its window)."""

    index: int
    pose: np.ndarray
    labels: dict[int, np.ndarray] = field(default_factory=dict)
    seconds: float = 0.0

    @property
    def moving(self) -> np.ndarray | None:
        return self.labels.get(self.index)


class OnlineMapper:
    """``add`` scans as they come; ``static_map``/``raw_map`` now; ``save``; ``close``."""

    def __init__(
        self,
        config: OnlineConfig | None = None,
        weights: str | Path | None = "default",
        work_dir: str | Path | None = None,
    ):
        config = config or OnlineConfig()
        if config.labeler.name == "mambamos" and weights not in (None, "default"):
            config = config.model_copy(
                update={"labeler": config.labeler.model_copy(update={"weights": Path(weights)})}
            )
        check_labeler(config.labeler)
        self.config = config
        self.base_config = config  # as given: close() derives the drive's settings from it
        self.labeler = make_labeler(config.labeler)
        window, stride = getattr(self.labeler, "window", 1), getattr(self.labeler, "stride", 1)
        remote = None
        if config.online.background and config.online.labeler_process:
            if hasattr(self.labeler, "predict"):  # a windowed labeler (MambaMOS)
                remote = WindowProcess(config.labeler)
        self.causal = CausalLabels(
            self.labeler, window, stride, config.online.background, remote=remote
        )
        self._temporary = None
        if work_dir is None:
            self._temporary = tempfile.TemporaryDirectory(prefix="staticmap-online-")
            work_dir = self._temporary.name
        self.work_dir = Path(work_dir)
        self.threshold = float(logit(np.array([config.labeler.threshold]))[0])
        self.integrator: VoxelMapIntegrator | None = None  # at the first scan (its pose source)
        self.space: LocalFreeSpace | None = None
        self.kept = KeptPoints(self.work_dir / "kept")
        self.intensity = FullIntensity(self.work_dir / "intensity")  # for close()
        self.closing: dict = {}  # what close() changed (report.json)
        self.sensor: SensorSide | SensorProcess | None = None  # at the first scan
        self._pending: tuple[Scan, SensorResult] | None = None  # integrated by the next call
        self._early: dict[int, np.ndarray] = {}  # log-odds of the scan not yet integrated
        self._one_blas_thread = OneBlasThread()  # the other core runs the sensor side, MOS
        self.origin = np.zeros(3)
        self.poses: list[np.ndarray] = []  # map frame (input frame minus ``origin``)
        self.timestamps: list[float] = []
        self.seconds: list[float] = []  # per add()
        self.labelled: set[int] = set()  # scans with ground-truth labels
        self.pose_source: str | None = None
        self.closed = False

    def __len__(self) -> int:
        return len(self.poses)

    def add(self, points, timestamp=None, intensity=None, pose=None, labels=None) -> ScanResult:
        """One scan: (N, 3) sensor-frame points, its time (s; later than the last scan's),
        (N,) intensity, a (4, 4) sensor-to-world pose (None: KISS-ICP) and, for scoring or the
        oracle labeler, (N,) SemanticKITTI labels."""
        if self.closed:
            raise RuntimeError("the mapper is closed: make a new OnlineMapper")
        start = time.perf_counter()
        with self._one_blas_thread:
            result = self._add(points, timestamp, intensity, pose, labels)
        result.seconds = time.perf_counter() - start
        self.seconds.append(result.seconds)
        return result

    def _add(self, points, timestamp, intensity, pose, labels) -> ScanResult:
        index = len(self.poses)
        points = checked_points(points, index)
        intensity = checked_column(intensity, len(points), "intensity", index, np.float32)
        labels = checked_column(labels, len(points), "labels", index, np.uint32)
        last = self.timestamps[-1] if self.timestamps else None
        stamp = checked_time(timestamp, last, index)
        given = None if self.pose_source is None else self.pose_source == "ground-truth"
        pose = checked_pose(pose, given, index)
        if self.labeler.needs_labels and labels is None:
            raise DataError(None, f"the {self.labeler.name} labeler needs labels", index)
        keep = crop_mask(points, self.config.crop)
        scan = Scan(
            points[keep],
            index=index,
            timestamp=stamp,
            intensity=None if intensity is None else intensity[keep],
            labels=None if labels is None else labels[keep],
            kept=keep,
        )
        if self.integrator is None:
            self._start(scan, pose)
        self.sensor.submit(scan)
        self._flush()  # the scan before, while the sensor side registers this one
        sensed = self.sensor.result()
        mos_pose = sensed.pose if pose is None else pose
        if index == 0:
            self.origin = local_origin(mos_pose[None])
        mos_pose = mos_pose.copy()
        mos_pose[:3, 3] -= self.origin
        self.poses.append(mos_pose)
        self.timestamps.append(stamp)
        result = ScanResult(index, self.pose(index))
        self._pending = (scan, sensed)
        result.labels.update(self._settle(self.causal.push(scan, mos_pose)))
        return result

    def ready(self, timeout: float | None = None) -> bool:
        """Wait until MambaMOS's process has loaded the weights (it starts with the mapper;
        until then the first windows wait for it); False on ``timeout``."""
        return self.causal.ready(timeout)

    def pose(self, index: int) -> np.ndarray:
        """Scan ``index``'s pose in the input frame."""
        pose = self.poses[index].copy()
        pose[:3, 3] += self.origin
        return pose

    def _start(self, scan: Scan, pose: np.ndarray | None) -> None:
        """The stages that need the first scan: odometry's derived settings, the ground
        segmenter's sensor height, the integrator's tolerances for the pose source."""
        config = self.config
        self.pose_source = "odometry" if pose is None else "ground-truth"
        odometry = ground = None
        if pose is None:
            from staticmap.poses.odometry_config import derive_config

            odometry = derive_config(config.odometry, [scan])
        if config.ground.enabled:
            ground = derived_ground(config.ground, [scan], samples=1)
            self.config = config = config.model_copy(update={"ground": ground})
        self.sensor = sensor_side(odometry, ground, config.online.sensor_process)
        integrator_config = config.integrator.for_pose_source(self.pose_source)
        self.config = config.model_copy(update={"integrator": integrator_config})
        self.integrator = VoxelMapIntegrator(
            integrator_config, self.work_dir / "scans", mos_threshold=self.threshold
        )
        self.space = LocalFreeSpace(
            self.integrator,
            config.online.refresh,
            config.online.margin,
            config.online.background,
            config.online.ray_stride,
        )

    def _flush(self) -> None:
        """Integrate the scan that waits for it (``add`` integrates each scan during the next
        call, while the sensor side works on the next scan)."""
        if self._pending is not None:
            pending, self._pending = self._pending, None
            self._integrate(*pending)

    def _integrate(self, scan: Scan, sensed: SensorResult) -> None:
        """Insert a scan (its log-odds come when its window is predicted, ``_settle``) and
        cast its rays once."""
        integrator, pose = self.integrator, self.poses[scan.index]
        world = scan.world_points(pose)
        check_in_grid(world, integrator.config.voxel_size, None, scan.index)
        moving_gt = None if scan.labels is None else is_moving(scan.labels)
        if moving_gt is not None:
            self.labelled.add(scan.index)
        self.kept.add(scan)
        if self.config.online.final_pass:
            self.intensity.add(scan.index, scan.intensity)
        integrator.add_scan(
            scan.index,
            world,
            pose[:3, 3],
            None,
            scan.intensity,
            moving_gt,
            scan.timestamp,
            sensed.ground,
            sensed.near,
        )
        if integrator.config.use_free_space:
            self.space.add_scan(scan.index)
        if scan.index in self._early:  # settled before the scan was integrated
            integrator.set_log_odds(scan.index, self._early.pop(scan.index))

    def _settle(self, settled) -> dict[int, np.ndarray]:
        """The log-odds of scans whose window came into the map (kept for the scan still to be
        integrated); their moving flags by the labels, one per input point (cropped points
        False), by scan index."""
        flags = {}
        waiting = None if self._pending is None else self._pending[0].index
        for scan, log_odds in settled:
            if scan.index == waiting:
                self._early[scan.index] = log_odds
            else:
                self.integrator.set_log_odds(scan.index, log_odds)
            moving = np.asarray(log_odds) > self.threshold
            flags[scan.index] = scan.per_input_point(moving, fill=False)
        return flags

    def _decided(self):
        """The integrator's map now (the window's void flags decided first), without the
        scans still waiting for their labels."""
        if self.integrator is None:
            raise RuntimeError("no scan has been added yet")
        self._flush()
        if not self.closed or not self.config.online.final_pass:
            self.space.decide()
        return self.integrator.streamed(without_late=True)

    def static_map(self) -> np.ndarray:
        """(M, 3) float32: the static map now, in the map frame (input frame minus ``origin``)."""
        chunks = [chunk.points[chunk.static] for chunk in self._decided().chunks()]
        return np.concatenate(chunks) if chunks else np.zeros((0, 3), np.float32)

    def raw_map(self) -> np.ndarray:
        """(M, 3) float32: every integrated scan's points under the voxel cap (map frame)."""
        chunks = [chunk.points for chunk in self._decided().chunks()]
        return np.concatenate(chunks) if chunks else np.zeros((0, 3), np.float32)

    def close(self) -> None:
        """Settle the last scans' labels (the window ending at the last scan) and, with
        ``online.final_pass``, cast every scan into the finished map (the batch pass)."""
        if self.closed:
            return
        self._flush()
        self._settle(self.causal.finish())
        self.causal.close()
        if self.space is not None:
            self.space.close()
        if self.sensor is not None:
            self.sensor.close()
        if self.integrator is not None and self.config.online.final_pass:
            self.closing = settle_drive(self)
            if self.integrator.config.use_free_space:
                self.integrator.integrate_free_space()
        elif self.integrator is not None and self.integrator.config.use_free_space:
            self.space.decide()
        self.closed = True

    def save(self, folder: str | Path, overwrite: bool = False, extra: dict | None = None) -> dict:
        """Write the outputs of ``staticmap build`` into ``folder`` (atomically: a work folder
        moved into place); returns the report (``extra`` joins it)."""
        from staticmap.pipeline.online_save import save_online

        if self.integrator is None:
            raise RuntimeError("no scan has been added yet")
        self._flush()
        self._settle(self.causal.finish())  # every scan in the files: the waiting ones now
        return save_online(self, Path(folder), overwrite, extra or {})

    def latency(self) -> dict:
        """Seconds per add(): p50, p95, max, mean, and the scans."""
        seconds = np.asarray(self.seconds)
        if not len(seconds):
            return {"scans": 0}
        p50, p95 = np.percentile(seconds, [50, 95])
        return {
            "scans": len(seconds),
            "p50_s": round(float(p50), 4),
            "p95_s": round(float(p95), 4),
            "max_s": round(float(seconds.max()), 4),
            "mean_s": round(float(seconds.mean()), 4),
        }

    def __enter__(self) -> OnlineMapper:
        return self

    def __exit__(self, *exc) -> None:
        self.cleanup()

    def cleanup(self) -> None:
        """Remove the work folder (the mapper's per-scan files) when the mapper made it."""
        self.causal.close()
        if self.space is not None:
            self.space.close()
        if self.sensor is not None:
            self.sensor.close()
        if self._temporary is not None:
            self._temporary.cleanup()
            self._temporary = None
