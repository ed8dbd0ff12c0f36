"""Loop closing in rounds: the pose graph's first solution re-places the local maps, and the
proximity source proposes again from there.

A revisit after a long drive with drift is usually first closed by place recognition a map or
two into it (map_closures needs no prior); the maps before that one were proposed from a prior
that was metres and degrees off, beyond what the verifying ICP converges from. Once the graph
has used the first closures, the drift around them is corrected and those maps' priors are good,
so SLAM systems (LIO-SAM, KISS-SLAM) search for loops again on the optimised poses. Here each
round proposes proximity candidates from the last solution's poses; pairs already closed, and
pairs whose guess moved too little since they were tried (``ProximityConfig.retry_shift``), are
not tried again. The same ICP and gates verify them, and the graph's drift and consistency gates
see every closure of every round.
"""

from __future__ import annotations

import logging
import time
from dataclasses import replace

import numpy as np

from staticmap.poses.graph import PoseGraphConfig, PoseGraphResult, optimize_pose_graph
from staticmap.poses.loops.closure import Closure
from staticmap.poses.loops.detector import LoopDetector
from staticmap.poses.loops.proximity import proximity_candidates
from staticmap.poses.trajectory import rotation_angle_deg

log = logging.getLogger(__name__)


def placed_maps(detector: LoopDetector, poses: np.ndarray) -> list:
    """The detector's local maps with anchor pose and centre taken from ``poses`` (N,4,4)."""
    return [
        replace(
            local,
            pose=poses[local.anchor],
            centre=poses[local.scans[0] : local.scans[1] + 1, :3, 3].mean(axis=0),
        )
        for local in detector.local_maps
    ]


def moved_enough(guess: np.ndarray, tried: list[np.ndarray], shift: float, turn_deg: float) -> bool:
    """Whether ``guess`` differs from every earlier guess by more than shift m or turn_deg."""
    for seen in tried:
        delta = np.linalg.inv(seen) @ guess
        angle = rotation_angle_deg(delta[:3, :3])
        if np.linalg.norm(delta[:3, 3]) <= shift and angle <= turn_deg:
            return False
    return True


def reverify(detector: LoopDetector, poses: np.ndarray) -> list[Closure]:
    """One more round of proximity candidates from ``poses``; the newly verified closures."""
    config = detector.config.proximity
    placed = placed_maps(detector, poses)
    closed = {closure.maps for closure in detector.closures}
    found = []
    for query in placed:
        for reference, guess in proximity_candidates(query, placed[: query.id], config):
            pair = (query.id, reference.id)
            if pair in closed or not moved_enough(
                guess, detector.tried.get(pair, []), config.retry_shift, config.retry_turn_deg
            ):
                continue
            offer = [("proximity", guess, 0)]
            closure = detector.verify_offers(
                detector.local_maps[reference.id], detector.local_maps[query.id], offer
            )
            if closure is not None:
                closed.add(pair)
                found.append(closure)
    return found


def close_loops(
    poses: np.ndarray,
    detector: LoopDetector,
    config: PoseGraphConfig | None = None,
    weak_scans: np.ndarray | None = None,
) -> PoseGraphResult:
    """The pose graph over the detector's closures, re-solved after each round that adds some
    (at most ``LoopClosureConfig.passes`` rounds; ``detector.rounds`` counts each's closures,
    ``detector.round_seconds`` is the later rounds' candidate search and ICP)."""
    result = optimize_pose_graph(poses, detector.closures, config, weak_scans)
    detector.rounds, detector.round_seconds = [len(detector.closures)], 0.0
    if "proximity" not in detector.sources:
        return result
    for _ in range(1, detector.config.passes):
        if not result.accepted:
            break  # nothing corrected: the poses are the odometry's, already searched
        start = time.perf_counter()
        found = reverify(detector, result.poses)
        detector.round_seconds += time.perf_counter() - start
        detector.rounds.append(len(found))
        if not found:
            break
        log.info(
            "loop round %d: %d more closures from the smoothed poses",
            len(detector.rounds),
            len(found),
        )
        result = optimize_pose_graph(poses, detector.closures, config, weak_scans)
    return result
