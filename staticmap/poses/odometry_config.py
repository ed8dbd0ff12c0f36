"""Odometry settings and the settings derived from the data (range, voxel size, kiss-icp's own config)."""

from __future__ import annotations

import numpy as np
from pydantic import BaseModel, Field

from staticmap.scan import Scan


class OdometryConfig(BaseModel):
    """Odometry settings; ``None`` means derived from the data (``derive_config``)."""

    max_range: float | None = Field(None, gt=0, description="m; None = from the scans")
    min_range: float = Field(0.0, ge=0, description="m")
    voxel_size: float | None = Field(None, gt=0, description="m; None = max_range / 100")
    deskew: bool = True
    min_points: int = Field(100, ge=3, description="fewer points in range: no ICP")
    max_step: float = Field(5.0, gt=0, description="m per scan before a jump is reported")
    max_deviation: float = Field(2.0, gt=0, description="m between ICP and the prediction")
    max_gap: float = Field(2.5, gt=1, description="scan periods before a time gap is a jump")
    min_fit: float = Field(
        0.2,
        ge=0,
        le=1,
        description="share of a scan's points near the "
        "previous scan's below which its registration is reported as poor",
    )
    start_refine: bool = Field(
        True,
        description="a drive whose first step is under slow_step: refine each pose "
        "point-to-plane against the local map until start_distance is travelled "
        "(staticmap.poses.start; point-to-point ICP slips on the road's rings at a standstill start)",
    )
    slow_step: float = Field(0.5, gt=0, description="m; a first step under it is a slow start")
    start_distance: float = Field(5.0, ge=0, description="m travelled before the refinement ends")
    quality_scans: int = Field(
        3, ge=1, description="scans in the map each scan's fit is measured against (fit_quality)"
    )
    max_num_threads: int = Field(0, ge=0, description="kiss-icp threads, 0 = all")


def derive_config(config: OdometryConfig, scans: list[Scan]) -> OdometryConfig:
    """Fill ``max_range`` (99.5th percentile of the sample's ranges, rounded up to 5 m, at
    most 200 m) and ``voxel_size`` (max_range / 100, as kiss-icp does) from sample scans."""
    max_range = config.max_range
    if max_range is None:
        ranges = [np.linalg.norm(s.points, axis=1) for s in scans if len(s)]
        ranges = np.concatenate(ranges) if ranges else np.zeros(0)
        ranges = ranges[np.isfinite(ranges)]
        top = float(np.percentile(ranges, 99.5)) if len(ranges) else 100.0
        max_range = float(np.clip(5.0 * np.ceil(top / 5.0 + 1e-9), 5.0, 200.0))
    voxel = config.voxel_size if config.voxel_size is not None else max(max_range / 100.0, 0.05)
    return config.model_copy(update={"max_range": max_range, "voxel_size": voxel})


def kiss_config(config: OdometryConfig):
    """The kiss-icp config for a derived ``OdometryConfig``."""
    from kiss_icp.config import load_config

    if config.max_range is None or config.voxel_size is None:
        raise ValueError("derive the odometry config first (max_range and voxel_size unset)")
    kiss = load_config(None)
    kiss.data.max_range = config.max_range
    kiss.data.min_range = config.min_range
    kiss.data.deskew = config.deskew
    kiss.mapping.voxel_size = config.voxel_size
    kiss.registration.max_num_threads = config.max_num_threads
    return kiss
