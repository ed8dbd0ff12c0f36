"""Given poses (``--poses ground-truth``) checked the way the odometry's are.

Each scan, range-masked and voxelized as kiss-icp does it for registration, is put at its
given pose and measured against the map built so far from the scans before it at theirs
(``staticmap.poses.fit_quality``). Not deskewed: a given pose is taken as the whole scan's.
"""

from __future__ import annotations

import logging

import numpy as np

from staticmap.poses.fit_quality import FitMeter, ScanQuality
from staticmap.poses.odometry import range_mask
from staticmap.poses.odometry_config import OdometryConfig
from staticmap.scan import Sequence

log = logging.getLogger(__name__)


def check_given_poses(
    sequence: Sequence, poses: np.ndarray, config: OdometryConfig
) -> list[ScanQuality]:
    """The fit of every scan of ``sequence`` at its pose in ``poses`` (N,4,4); ``config`` is a
    derived odometry config (its range and voxel size)."""
    from kiss_icp.voxelization import voxel_down_sample

    if config.max_range is None or config.voxel_size is None:
        raise ValueError("derive the odometry config first (max_range and voxel_size unset)")
    voxel = float(config.voxel_size)
    meter = FitMeter(voxel, config.quality_scans)
    qualities = []
    for scan, pose in zip(sequence, np.asarray(poses, np.float64)):
        mask = range_mask(scan.points, config.min_range, config.max_range)
        points = scan.points[mask].astype(np.float64)
        if len(points) < config.min_points:
            qualities.append(ScanQuality())
            continue
        frame = voxel_down_sample(points, 0.5 * voxel)
        source = voxel_down_sample(frame, 1.5 * voxel)
        qualities.append(meter.measure(source, pose))
        meter.remember(frame, pose)
    log.debug("checked %d given poses against the map so far", len(qualities))
    return qualities
