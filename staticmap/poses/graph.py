"""Pose-graph smoothing in GTSAM: odometry between-factors plus robust loop-closure factors.

The graph has one ``Pose3`` variable per scan, a tight prior on the first pose, a
``BetweenFactorPose3`` per consecutive pair (the odometry increment, with a diagonal noise
model; scans the odometry flagged as degenerate or jumping get a much weaker one), and a
``BetweenFactorPose3`` per loop closure with a robust kernel (Cauchy by default, or Huber).

Closures go through three defences before they can bend the trajectory:

1. a drift gate: the correction a closure asks for must be one the odometry could plausibly
   have drifted over the distance travelled between its two scans;
2. the robust kernel during Levenberg-Marquardt, started from a solution in which the
   gated closures are trusted (so a true closure with a large drift correction is not
   mistaken for an outlier at the odometry initialisation). The Cauchy width is 10 loop
   sigmas (1 m / 5 degrees): a Cauchy cost grows only logarithmically, and with a narrow
   kernel a lone true closure loses against the cost of bending hundreds of odometry
   factors (measured: width 3 drops the single closure of a simulated loop with a
   0.05 deg/scan yaw drift; width 10 keeps it and cuts the ATE from 4.9 m to 0.3 m);
3. a consistency check after the solve: a closure whose residual stays far above its noise
   model is inconsistent with the rest of the graph; it is dropped and the graph re-solved.

With no accepted closure the odometry is returned unchanged: smoothing never makes a
loop-free trajectory worse.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import BaseModel, Field

from staticmap.poses.graph_gtsam import closure_residual, solve_graph
from staticmap.poses.loops.closure import Closure
from staticmap.poses.trajectory import rotation_angle_deg

log = logging.getLogger(__name__)


class PoseGraphConfig(BaseModel):
    """Noise models, robust kernel and closure gates of the pose graph."""

    odometry_sigma_translation: float = Field(0.05, gt=0, description="m per scan")
    odometry_sigma_rotation_deg: float = Field(0.1, gt=0, description="degrees per scan")
    weak_factor: float = Field(100.0, ge=1, description="sigma multiplier for flagged scans")
    loop_sigma_translation: float = Field(0.1, gt=0, description="m")
    loop_sigma_rotation_deg: float = Field(0.5, gt=0, description="degrees")
    robust_kernel: Literal["cauchy", "huber"] = "cauchy"
    kernel_width: float = Field(10.0, gt=0, description="in loop sigmas (10: 1 m / 5 deg)")
    gate_translation_m: float = Field(3.0, ge=0, description="allowed correction at zero travel")
    gate_translation_fraction: float = Field(0.2, ge=0, description="allowed drift per m travelled")
    gate_rotation_deg: float = Field(
        3.0, ge=0, description="allowed rotation correction at zero travel"
    )
    gate_rotation_deg_per_m: float = Field(0.1, ge=0, description="allowed rotation drift per m")
    consistency_sigmas: float = Field(5.0, gt=0, description="max closure residual after the solve")
    max_iterations: int = Field(100, ge=1)


@dataclass
class PoseGraphResult:
    """Smoothed poses and the fate of every closure offered to the graph."""

    poses: np.ndarray
    accepted: list[Closure] = field(default_factory=list)
    rejected: list[tuple[Closure, str]] = field(default_factory=list)
    initial_error: float = 0.0
    final_error: float = 0.0


def optimize_pose_graph(
    odometry_poses: np.ndarray,
    closures: list[Closure],
    config: PoseGraphConfig | None = None,
    weak_scans: np.ndarray | None = None,
) -> PoseGraphResult:
    """Build and solve the pose graph; ``weak_scans`` (bool, N) marks scans odometry distrusts."""
    config = config or PoseGraphConfig()
    poses = np.asarray(odometry_poses, dtype=np.float64)
    if poses.ndim != 3 or poses.shape[1:] != (4, 4):
        raise ValueError(f"odometry poses must be (N, 4, 4), got {poses.shape}")
    n = len(poses)
    weak = np.zeros(n, bool) if weak_scans is None else np.asarray(weak_scans, bool)
    result = PoseGraphResult(poses=poses.copy())
    candidates = []
    for closure in closures:
        problem = _gate(closure, poses, config)
        if problem:
            result.rejected.append((closure, problem))
            log.info("closure %d->%d rejected: %s", closure.source, closure.target, problem)
        else:
            candidates.append(closure)
    while candidates:
        # Trusted solve first (Gaussian loops), then the robust solve started from it.
        trusted, _ = solve_graph(poses, weak, candidates, config, robust=False, initial=poses)
        smoothed, errors = solve_graph(
            poses, weak, candidates, config, robust=True, initial=trusted
        )
        residuals = [closure_residual(c, smoothed, config) for c in candidates]
        worst = int(np.argmax(residuals))
        if residuals[worst] <= config.consistency_sigmas:
            result.poses, result.accepted = smoothed, candidates
            result.initial_error, result.final_error = errors
            break
        closure = candidates.pop(worst)
        reason = f"inconsistent with the graph ({residuals[worst]:.1f} sigmas after smoothing)"
        result.rejected.append((closure, reason))
        log.info("closure %d->%d rejected: %s", closure.source, closure.target, reason)
    if not result.accepted:
        log.debug("no accepted loop closure: the smoothed trajectory is the odometry")
    return result


def _gate(closure: Closure, poses: np.ndarray, config: PoseGraphConfig) -> str:
    n = len(poses)
    if (
        not (0 <= closure.source < n and 0 <= closure.target < n)
        or closure.source == closure.target
    ):
        return f"scan indices {closure.source}, {closure.target} not in 0..{n - 1} or equal"
    lo, hi = sorted((closure.source, closure.target))
    travel = float(np.linalg.norm(np.diff(poses[lo : hi + 1, :3, 3], axis=0), axis=1).sum())
    predicted = np.linalg.inv(poses[closure.target]) @ poses[closure.source]
    error = np.linalg.inv(predicted) @ closure.relative_pose
    translation = float(np.linalg.norm(error[:3, 3]))
    rotation = float(rotation_angle_deg(error[:3, :3]))
    max_t = config.gate_translation_m + config.gate_translation_fraction * travel
    max_r = config.gate_rotation_deg + config.gate_rotation_deg_per_m * travel
    if translation > max_t or rotation > max_r:
        return (
            f"asks for a {translation:.1f} m / {rotation:.1f} deg correction after {travel:.0f} m"
            f" of travel (drift gate {max_t:.1f} m / {max_r:.1f} deg)"
        )
    return ""
