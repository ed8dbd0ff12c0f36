"""close(): the whole drive's settings and poses, then every scan integrated again.

Online, each scan enters the map with the settings known at the first scan and at its odometry
pose (KISS-ICP against the scans before it only). At ``close`` the whole drive is known, so the
final pass gets what ``staticmap build`` gives its map: the settings the build derives from the
drive (``drive_facts``, ``after_poses``: beam spacing, travel between scans, ground spread) and,
for odometry poses, the scan-to-map refinement against the scans on both sides (``refine``), with
d_p from its measured residual. Every scan is integrated again at its final pose with the labels
it has into a new map (the old one's files go), and the final pass casts them all.
"""

from __future__ import annotations

import logging
import shutil
from pathlib import Path

import numpy as np
from tqdm import tqdm

from staticmap.integrator import VoxelMapIntegrator
from staticmap.integrator.store import read_points
from staticmap.pipeline.derived import drive_facts
from staticmap.pipeline.effective import after_poses
from staticmap.pipeline.ground import GroundSegmenter
from staticmap.scan import Scan

logger = logging.getLogger(__name__)


class FullIntensity:
    """Every point's intensity per scan, on disk: the integrator keeps only the raw map's, and a
    scan integrated again at another pose keeps other points."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)

    def add(self, index: int, intensity: np.ndarray | None) -> None:
        if intensity is not None:
            self.folder.mkdir(parents=True, exist_ok=True)
            np.save(self.folder / f"{index:06d}.npy", np.asarray(intensity, np.float32))

    def read(self, index: int) -> np.ndarray | None:
        path = self.folder / f"{index:06d}.npy"
        return np.load(path) if path.exists() else None


class StoredScans:
    """The integrator's stored scans as a sequence, in the sensor frame (what ``drive_facts``
    and the refinement read)."""

    def __init__(self, integrator: VoxelMapIntegrator, poses: list, timestamps: list):
        self.store, self.poses, self.timestamps = integrator.store, poses, timestamps
        self.count = len(integrator.scans)

    def __len__(self) -> int:
        return self.count

    def __getitem__(self, index: int) -> Scan:
        world = read_points(self.store.scan_file(index))[0].astype(np.float64)
        pose = self.poses[index]
        sensor = (world - pose[:3, 3]) @ pose[:3, :3]
        return Scan(sensor, index=index, timestamp=self.timestamps[index])


def refined_poses(view: StoredScans, poses: np.ndarray, config) -> tuple[np.ndarray, dict]:
    """The poses refined scan to map (``poses.refine.refine_poses``) and its report."""
    from kiss_icp.voxelization import voxel_down_sample

    from staticmap.poses.refine import refine_poses

    clouds = []
    for index in tqdm(range(len(view)), "close: scans for the refinement", disable=None):
        points = np.asarray(view[index].points, np.float64)
        clouds.append(voxel_down_sample(points, config.reference_voxel))
    result = refine_poses(clouds, poses, config)
    return result.poses, result.as_dict()


def settle_drive(mapper) -> dict:
    """Derive the drive's settings, refine odometry poses, integrate every scan again into a
    new map (``mapper.integrator``, ``mapper.poses`` replaced); returns what changed."""
    old, config = mapper.integrator, mapper.base_config
    count = len(old.scans)
    view = StoredScans(old, mapper.poses, mapper.timestamps)
    poses = np.asarray(mapper.poses[:count])
    report: dict = {"refined": False}
    residual = None
    if mapper.pose_source == "odometry" and config.refine.enabled and count >= 2:
        poses, refinement = refined_poses(view, poses, config.refine)
        residual = refinement.get("residual_after_cm")
        report.update(refined=True, refinement=refinement)
    ground = GroundSegmenter(mapper.config.ground) if mapper.config.ground.enabled else None
    facts = drive_facts(view, poses, config.derived.samples, ground, config.derived.ground_pairs)
    settled = after_poses(config, facts, mapper.pose_source, residual)
    report["facts"] = facts
    integrator = VoxelMapIntegrator(
        settled.integrator, Path(old.work_dir).parent / "settled", mapper.integrator.mos_threshold
    )
    before = np.asarray(mapper.poses[:count])
    for index in tqdm(range(count), "close: integrating again", disable=None):
        _integrate_again(integrator, old, index, before[index], poses[index], mapper)
    shutil.rmtree(old.work_dir, ignore_errors=True)
    mapper.integrator = integrator
    mapper.poses[:count] = list(poses)
    mapper.config = mapper.config.model_copy(update={"integrator": settled.integrator})
    moved = np.linalg.norm(poses[:, :3, 3] - before[:, :3, 3], axis=1)
    report["pose_change_cm"] = {
        "median": round(float(np.median(moved)) * 100, 2),
        "max": round(float(moved.max()) * 100, 2),
    }
    logger.info(
        "close: settings of the whole drive (%s), poses %s (moved median %.1f cm)",
        facts,
        "refined" if report["refined"] else "as they were",
        report["pose_change_cm"]["median"],
    )
    return report


def _integrate_again(integrator, old, index: int, before, after, mapper) -> None:
    data = old.store.read(index)
    change = after @ np.linalg.inv(before)
    world = data["points"].astype(np.float64) @ change[:3, :3].T + change[:3, 3]
    ground, near_ground = data["ground"], data["mos_ground"] & ~data["ground"]
    segmented = mapper.config.ground.enabled
    integrator.add_scan(
        index,
        world.astype(np.float32),
        after[:3, 3],
        data["log_odds"],
        mapper.intensity.read(index),
        data["moving_gt"],
        mapper.timestamps[index],
        ground if segmented else None,
        near_ground if segmented else None,
    )
