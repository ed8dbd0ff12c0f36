"""The poses stage chain: odometry -> loop closures -> pose graph -> evaluation.

Each stage is callable on its own (``run_odometry``, ``LoopDetector``, ``optimize_pose_graph``,
``trajectory_error``); ``estimate_poses`` chains them in one pass over the sequence, so a lazy
sequence is read once::

    from staticmap import open_sequence
    from staticmap.poses.pipeline import PosesConfig, estimate_poses
    from staticmap.poses.output import write_outputs

    sequence = open_sequence("data/sim")
    result = estimate_poses(sequence, PosesConfig())
    result.poses, result.closures, result.errors      # smoothed (N,4,4), closures, ATE/RPE
    write_outputs(result, "runs/sim", sequence.poses)  # what `staticmap poses` writes

Stage by stage (e.g. to feed the loop detector poses of your own)::

    config = resolve_config(PosesConfig(), sequence)  # max range / voxel from the data
    detector = LoopDetector(config.loops, config.odometry.max_range)
    frames = []
    run = run_odometry(sequence, config.odometry,
                       lambda f: detector.add(len(frames), f.points, f.pose) or frames.append(f.index))
    detector.finish()
    graph = close_loops(run.poses, detector, config.graph)  # or optimize_pose_graph: one round
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from pydantic import BaseModel

from staticmap.poses.fit_quality import ScanQuality
from staticmap.poses.graph import PoseGraphConfig, optimize_pose_graph
from staticmap.poses.loop_passes import close_loops
from staticmap.poses.loops.closure import Closure
from staticmap.poses.loops.detector import LoopClosureConfig, LoopDetector
from staticmap.poses.odometry import Odometry, OdometryFrame
from staticmap.poses.odometry_config import OdometryConfig, derive_config
from staticmap.poses.quality_summary import summarize_quality, warn_about
from staticmap.poses.refine import RefineConfig, refine_poses
from staticmap.poses.trajectory import trajectory_error
from staticmap.scan import Sequence

log = logging.getLogger(__name__)


class PosesConfig(BaseModel):
    """Settings of the whole poses chain (one section per stage)."""

    odometry: OdometryConfig = OdometryConfig()
    loops: LoopClosureConfig = LoopClosureConfig()
    graph: PoseGraphConfig = PoseGraphConfig()
    refine: RefineConfig = RefineConfig()
    detect_loops: bool = True
    sample_scans: int = 5


@dataclass
class OdometryRun:
    """Odometry poses (N,4,4), per-scan status and frame timestamps."""

    poses: np.ndarray
    status: list[str]
    timestamps: np.ndarray
    seconds: float = 0.0
    fits: list[float] = field(default_factory=list)  # share of each scan's points near the last
    reseeded: list[bool] = field(default_factory=list)
    qualities: list[ScanQuality] = field(default_factory=list)  # each scan's fit to the map
    converged: list[bool] = field(default_factory=list)  # whether each scan's ICP settled
    start_refined: int = 0  # scans the slow start refined point-to-plane

    def registration(self) -> dict:
        """How the registration went, scan by scan (trajectory.json and report.json)."""
        status = np.asarray(self.status)
        fits = np.asarray(self.fits, dtype=np.float64)
        finite = fits[np.isfinite(fits)]
        return {
            "fit_median": round(float(np.median(finite)), 4) if len(finite) else None,
            "fit_min": round(float(np.min(finite)), 4) if len(finite) else None,
            "poor_scans": np.flatnonzero(status == "poor").tolist(),
            "reseeded_scans": np.flatnonzero(np.asarray(self.reseeded, bool)).tolist(),
            "jump_scans": np.flatnonzero(status == "jump").tolist(),
            "degenerate_scans": np.flatnonzero(status == "degenerate").tolist(),
            "unconverged_scans": np.flatnonzero(~np.asarray(self.converged, bool)).tolist(),
            "start_refined_scans": self.start_refined,
            "quality": summarize_quality(self.qualities),
        }


@dataclass
class PosesResult:
    """Everything the poses chain produced."""

    config: PosesConfig
    odometry: OdometryRun
    poses: np.ndarray
    closures: list[Closure] = field(default_factory=list)
    rejected: list[tuple[Closure, str]] = field(default_factory=list)
    candidates: int = 0
    local_maps: int = 0
    # Per candidate source: candidates proposed, verified by ICP, used by the graph.
    sources: dict[str, dict[str, int]] = field(default_factory=dict)
    seconds: dict[str, float] = field(default_factory=dict)
    errors: dict[str, dict] | None = None
    graph_poses: np.ndarray | None = None  # the pose graph's, before the refinement
    refinement: dict | None = None  # staticmap.poses.refine.RefineResult.as_dict()


def resolve_config(config: PosesConfig | None, sequence: Sequence) -> PosesConfig:
    """The config with data-derived odometry settings filled in from a few sample scans."""
    config = config or PosesConfig()
    if len(sequence) == 0:
        from staticmap.errors import DataError

        raise DataError(sequence.path, "the sequence has no scans")
    count = min(config.sample_scans, len(sequence))
    picks = np.unique(np.linspace(0, len(sequence) - 1, count).astype(int))
    odometry = derive_config(config.odometry, [sequence[int(i)] for i in picks])
    return config.model_copy(update={"odometry": odometry})


def run_odometry(
    sequence: Sequence,
    config: OdometryConfig,
    on_frame: Callable[[OdometryFrame], None] | None = None,
    progress: bool = True,
) -> OdometryRun:
    """KISS-ICP over the sequence; ``on_frame`` sees each registered frame (deskewed points)."""
    from tqdm.auto import tqdm

    odometry = Odometry(config)
    poses, status, stamps, fits, reseeded, qualities, converged = [], [], [], [], [], [], []
    busy = 0.0
    for scan in tqdm(
        sequence, total=len(sequence), unit=" scans", desc="odometry", disable=not progress
    ):
        start = time.perf_counter()
        frame = odometry.register(scan)
        busy += time.perf_counter() - start
        poses.append(frame.pose)
        status.append(frame.status)
        fits.append(frame.fit)
        reseeded.append(frame.reseeded)
        qualities.append(frame.quality)
        converged.append(frame.converged)
        stamps.append(scan.timestamp)
        if on_frame is not None:
            on_frame(frame)
    warn_about(summarize_quality(qualities), str(sequence.path), "odometry")
    stamps = np.asarray(stamps, dtype=np.float64)
    if len(stamps) > 1 and not np.all(np.diff(stamps) > 0):
        repeats = int(np.sum(np.diff(stamps) <= 0))
        log.warning(
            "%s: %d scan timestamps do not increase (duplicates or out of order)",
            sequence.path,
            repeats,
        )
    return OdometryRun(
        np.stack(poses),
        status,
        stamps,
        busy,
        fits,
        reseeded,
        qualities,
        converged,
        odometry.start_refined,
    )


def estimate_poses(
    sequence: Sequence,
    config: PosesConfig | None = None,
    progress: bool = True,
    on_pose: Callable[[int, np.ndarray], None] | None = None,
) -> PosesResult:
    """Odometry, loop closures and pose-graph smoothing of a sequence, evaluated on its GT.

    ``on_pose(position, odometry pose)`` sees each scan's odometry pose as soon as it is
    registered (a labeler in another process starts on it at once)."""
    config = resolve_config(config, sequence)
    detector = (
        LoopDetector(config.loops, config.odometry.max_range) if config.detect_loops else None
    )
    loop_seconds = [0.0]
    position = [0]  # closures and the graph index scans by position in the sequence
    clouds: list[np.ndarray] = []  # each scan's points for the refinement, thinned
    from kiss_icp.voxelization import voxel_down_sample

    def feed(frame: OdometryFrame) -> None:
        if config.refine.enabled:
            points = np.asarray(frame.points, np.float64)
            clouds.append(voxel_down_sample(points, config.refine.reference_voxel))
        if detector is not None:
            start = time.perf_counter()
            detector.add(position[0], frame.points, frame.pose)
            loop_seconds[0] += time.perf_counter() - start
        if on_pose is not None:
            on_pose(position[0], frame.pose)
        position[0] += 1

    odometry = run_odometry(sequence, config.odometry, feed, progress)
    closures: list[Closure] = []
    if detector is not None:
        start = time.perf_counter()
        closures = detector.finish()
        loop_seconds[0] += time.perf_counter() - start
    start = time.perf_counter()
    weak = np.array([s != "ok" for s in odometry.status])
    later_rounds = 0.0
    if detector is not None:  # the graph, then more rounds of candidates from its solution
        graph = close_loops(odometry.poses, detector, config.graph, weak)
        later_rounds = detector.round_seconds  # loop detection's time, not the graph's
        loop_seconds[0] += later_rounds
    else:
        graph = optimize_pose_graph(odometry.poses, closures, config.graph, weak)
    graph_seconds = time.perf_counter() - start - later_rounds
    poses, refinement = graph.poses, None
    if config.refine.enabled and len(clouds) >= 2:
        refined = refine_poses(clouds, graph.poses, config.refine)
        poses, refinement = refined.poses, refined.as_dict()
    result = PosesResult(
        config=config,
        odometry=odometry,
        poses=poses,
        graph_poses=graph.poses,
        refinement=refinement,
        closures=graph.accepted,
        rejected=graph.rejected,
        candidates=detector.candidates if detector else 0,
        local_maps=len(detector.local_maps) if detector else 0,
        sources=source_counts(detector.counts, graph.accepted) if detector else {},
        seconds={
            "odometry": odometry.seconds,
            "loops": loop_seconds[0],
            "graph": graph_seconds,
            "refine": refinement["seconds"] if refinement else 0.0,
        },
    )
    if not config.detect_loops:
        log.info("loop detection is off: the smoothed poses are the odometry poses")
    elif not graph.accepted:
        per_source = ", ".join(
            f"{n} from {source}"
            for source, n in ((s, c["candidates"]) for s, c in result.sources.items())
        )
        # A drive that never returns to a place has none to find: normal, not a warning.
        log.info("no loop closure: normal for a drive that does not come back")
        log.debug(
            "no closure among the candidates (%s): the smoothed poses are the odometry's",
            per_source,
        )
    result.errors = evaluate(result, sequence.poses)
    return result


def source_counts(
    counts: dict[str, dict[str, int]], used: list[Closure]
) -> dict[str, dict[str, int]]:
    """Candidates and verified closures per source, with the closures the graph used."""
    return {
        source: dict(count, used=sum(source in c.origins for c in used))
        for source, count in counts.items()
    }


def evaluate(result: PosesResult, reference: np.ndarray | None) -> dict[str, dict] | None:
    """ATE/RPE of the odometry and the smoothed poses against ground truth, if any."""
    if reference is None:
        return None
    reference = np.asarray(reference, dtype=np.float64)
    if reference.shape != result.poses.shape or len(reference) < 3:
        log.warning(
            "ground-truth poses %s do not match %d scans: no evaluation",
            reference.shape,
            len(result.poses),
        )
        return None
    return {
        "odometry": trajectory_error(result.odometry.poses, reference).as_dict(),
        "smoothed": trajectory_error(result.poses, reference).as_dict(),
    }
