"""Geometric verification of a loop candidate: ICP between local maps, then voxel overlap."""

from __future__ import annotations

import logging

import numpy as np

log = logging.getLogger(__name__)


def ground_height(points: np.ndarray, radius: float = 15.0, cell: float = 1.0) -> float:
    """Median height of the lowest point per ``cell`` within ``radius`` of the map origin."""
    near = points[np.linalg.norm(points[:, :2], axis=1) < radius]
    if len(near) == 0:
        return 0.0
    cells = np.floor(near[:, :2] / cell).astype(np.int64)
    order = np.lexsort((near[:, 2], cells[:, 1], cells[:, 0]))
    sorted_cells = cells[order]
    first = np.r_[True, (np.diff(sorted_cells, axis=0) != 0).any(axis=1)]
    return float(np.median(near[order][first, 2]))


def voxel_overlap(a: np.ndarray, b: np.ndarray, voxel: float) -> float:
    """Shared occupied voxels of two clouds (same frame) over the smaller one's count."""
    keys_a = np.unique(np.floor(a / voxel).astype(np.int64), axis=0)
    keys_b = np.unique(np.floor(b / voxel).astype(np.int64), axis=0)
    if len(keys_a) == 0 or len(keys_b) == 0:
        return 0.0
    joined = np.concatenate([keys_a, keys_b])
    shared = len(joined) - len(np.unique(joined, axis=0))
    return shared / min(len(keys_a), len(keys_b))


def verify_candidate(
    reference, query, t_query_ref: np.ndarray, config, max_correction: float | None = None
):
    """A ``Closure`` (query anchor -> reference anchor) if ICP and overlap accept, else None.

    ``max_correction`` (m the ICP may move the guess) defaults to ``config.max_icp_correction``;
    a guess from the odometry prior is allowed its drift on top."""
    import open3d as o3d

    from staticmap.poses.loops.closure import Closure

    source = o3d.geometry.PointCloud(
        o3d.utility.Vector3dVector(reference.points.astype(np.float64))
    )
    target = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(query.points.astype(np.float64)))
    target.estimate_normals(
        o3d.geometry.KDTreeSearchParamHybrid(radius=3 * config.voxel_size, max_nn=20)
    )
    result = o3d.pipelines.registration.registration_icp(
        source,
        target,
        config.icp_distance,
        t_query_ref,
        o3d.pipelines.registration.TransformationEstimationPointToPlane(),
        o3d.pipelines.registration.ICPConvergenceCriteria(max_iteration=50),
    )
    refined = np.asarray(result.transformation)
    correction = float(np.linalg.norm((np.linalg.inv(t_query_ref) @ refined)[:3, 3]))
    moved = reference.points @ refined[:3, :3].T + refined[:3, 3]
    overlap = voxel_overlap(moved, query.points, 2 * config.voxel_size)
    verdict = (
        result.fitness >= config.min_fitness
        and result.inlier_rmse <= config.max_rmse
        and overlap >= config.min_overlap
        and correction <= (config.max_icp_correction if max_correction is None else max_correction)
    )
    log.info(
        "loop candidate maps %d->%d (scans %d->%d): fitness %.2f rmse %.2f overlap %.2f "
        "ICP moved %.2f m: %s",
        query.id,
        reference.id,
        query.anchor,
        reference.anchor,
        result.fitness,
        result.inlier_rmse,
        overlap,
        correction,
        "accepted" if verdict else "rejected",
    )
    if not verdict:
        return None
    return Closure(
        source=query.anchor,
        target=reference.anchor,
        relative_pose=np.linalg.inv(refined),
        fitness=float(result.fitness),
        rmse=float(result.inlier_rmse),
        overlap=overlap,
    )
