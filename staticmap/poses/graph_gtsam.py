"""The GTSAM side of the pose graph: factors, noise models, robust kernel, LM solve.

Variables are ``Pose3`` keyed by scan position. Tangent order in GTSAM is (rotation,
translation), so noise sigmas are [rx, ry, rz, tx, ty, tz].
"""

from __future__ import annotations

import numpy as np


def closure_residual(closure, poses: np.ndarray, config) -> float:
    """Largest whitened residual component of a closure on a trajectory."""
    import gtsam

    predicted = gtsam.Pose3(np.linalg.inv(poses[closure.target]) @ poses[closure.source])
    error = gtsam.Pose3.Logmap(predicted.between(gtsam.Pose3(closure.relative_pose)))
    sigmas = loop_sigmas(config)
    return float(np.max(np.abs(error) / sigmas))


def loop_sigmas(config) -> np.ndarray:
    rot = np.radians(config.loop_sigma_rotation_deg)
    return np.array([rot, rot, rot] + [config.loop_sigma_translation] * 3)


def solve_graph(
    poses: np.ndarray, weak: np.ndarray, closures: list, config, robust: bool, initial: np.ndarray
) -> tuple[np.ndarray, tuple[float, float]]:
    """Levenberg-Marquardt on the graph from ``initial``; poses and (start, end) error."""
    import gtsam

    graph = gtsam.NonlinearFactorGraph()
    prior = gtsam.noiseModel.Diagonal.Sigmas(np.full(6, 1e-6))
    graph.add(gtsam.PriorFactorPose3(0, gtsam.Pose3(poses[0]), prior))
    rot = np.radians(config.odometry_sigma_rotation_deg)
    odo_sigmas = np.array([rot] * 3 + [config.odometry_sigma_translation] * 3)
    normal = gtsam.noiseModel.Diagonal.Sigmas(odo_sigmas)
    weakened = gtsam.noiseModel.Diagonal.Sigmas(odo_sigmas * config.weak_factor)
    for i in range(1, len(poses)):
        delta = gtsam.Pose3(np.linalg.inv(poses[i - 1]) @ poses[i])
        graph.add(gtsam.BetweenFactorPose3(i - 1, i, delta, weakened if weak[i] else normal))
    loop_noise = gtsam.noiseModel.Diagonal.Sigmas(loop_sigmas(config))
    if robust:
        kernel = (
            gtsam.noiseModel.mEstimator.Cauchy.Create(config.kernel_width)
            if config.robust_kernel == "cauchy"
            else gtsam.noiseModel.mEstimator.Huber.Create(config.kernel_width)
        )
        loop_noise = gtsam.noiseModel.Robust.Create(kernel, loop_noise)
    for closure in closures:
        graph.add(
            gtsam.BetweenFactorPose3(
                closure.target, closure.source, gtsam.Pose3(closure.relative_pose), loop_noise
            )
        )
    values = gtsam.Values()
    for i, pose in enumerate(initial):
        values.insert(i, gtsam.Pose3(pose))
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(config.max_iterations)
    optimizer = gtsam.LevenbergMarquardtOptimizer(graph, values, params)
    start_error = graph.error(values)
    solution = optimizer.optimize()
    out = np.stack([solution.atPose3(i).matrix() for i in range(len(poses))])
    return out, (float(start_error), float(graph.error(solution)))
