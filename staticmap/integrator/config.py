"""Settings of the voxel map integrator."""

from __future__ import annotations

from pydantic import BaseModel, Field


class IntegratorConfig(BaseModel):
    voxel_size: float = Field(0.1, gt=0.0, description="voxel edge in metres")
    max_points_per_voxel: int = Field(
        60, ge=0, description="points kept per voxel (0: no cap); bounds memory by the mapped area"
    )
    use_mos: bool = Field(True, description="drop points the labeler judges moving")
    use_free_space: bool = Field(True, description="drop points in voxels that rays see through")
    sensor_noise: float = Field(
        0.25, ge=0.0, description="d_s: the last metres of each ray before its hit mark nothing free"
    )
    pose_error: int = Field(
        1, ge=0, le=3, description="d_p in voxels: hits and unknown space are dilated by this much "
        "(with ground-truth poses)"
    )
    estimated_pose_error: int = Field(
        2, ge=0, le=3, description="d_p with estimated poses (odometry, smoothed): their error "
        "lets rays see through static surfaces at d_p = 1 (SA 97.9 instead of 99.6 on a simulated "
        "drive with KISS-ICP poses)"
    )
    min_free_scans: int = Field(
        1, ge=1, description="scans that must see a voxel free before its points are dropped"
    )
    free_neighbours: float = Field(
        1.0, ge=0.0, le=1.0,
        description="share of the d_p neighbourhood that must be seen free too (1: all, DUFOMap)",
    )
    free_space_range: float = Field(60.0, gt=0.0, description="free space is marked up to this range")
    ray_step: float = Field(1.0, gt=0.0, le=1.0, description="ray sample spacing, in voxel sizes")
    ray_stride: int = Field(1, ge=1, description="cast every n-th ray of a scan")
    chunk_samples: int = Field(
        500_000, ge=10_000,
        description="ray samples processed at once (bounds memory; smaller chunks stay in cache)",
    )
