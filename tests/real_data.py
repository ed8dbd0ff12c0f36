"""Where the real scans of ``../shared/data`` are, and a skip with the reason when they are not."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

SHARED_DATA = Path(
    os.environ.get(
        "STATICMAP_SHARED_DATA", Path(__file__).resolve().parents[1].parent / "shared" / "data"
    )
)
KITTI360_DRIVE = SHARED_DATA / "kitti360_drive" / "velodyne"


def require_kitti360() -> Path:
    """The 30-scan KITTI-360 drive, or a skip that says where it was looked for."""
    if not KITTI360_DRIVE.is_dir() or not any(KITTI360_DRIVE.glob("*.bin")):
        pytest.skip(
            f"real KITTI-360 scans not found at {KITTI360_DRIVE} (set STATICMAP_SHARED_DATA)"
        )
    return KITTI360_DRIVE


NUSCENES_SCENES = ("nuscenes_0001", "nuscenes_0002", "nuscenes_0004")


def require_nuscenes(scene: str = "nuscenes_0001") -> Path:
    """A shared nuScenes scene (SemanticKITTI layout with lidarseg/), or a skip that says where
    it was looked for."""
    folder = SHARED_DATA / scene
    if not (folder / "velodyne").is_dir() or not (folder / "lidarseg").is_dir():
        pytest.skip(f"nuScenes scene not found at {folder} (set STATICMAP_SHARED_DATA)")
    return folder
