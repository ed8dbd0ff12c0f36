"""KITTI raw drives (velodyne_points + timestamps + OXTS poses) and KITTI-360 drives
(data_3d_raw + data_poses), laid out by the test from simulated scans, and the real KITTI-360
scans in shared/data laid out the same way (linked, not copied)."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from typer.testing import CliRunner

from staticmap.cli import app
from staticmap.datasets import open_sequence
from staticmap.datasets.kitti_raw import EARTH_RADIUS_M
from staticmap.errors import DataError
from staticmap.io import kitti
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

FRAMES = 5
REAL = Path(__file__).resolve().parents[2] / "shared" / "data" / "kitti360_drive" / "velodyne"
if not REAL.is_dir():
    REAL = Path("/work/shared/data/kitti360_drive/velodyne")


def rigid(seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    transform = np.eye(4)
    transform[:3, :3] = Rotation.from_rotvec(rng.normal(scale=0.05, size=3)).as_matrix()
    transform[:3, 3] = rng.normal(scale=0.5, size=3)
    return transform


def numbers(matrix: np.ndarray) -> str:
    return " ".join(f"{v:.12e}" for v in matrix[:3, :4].reshape(-1))


@pytest.fixture(scope="module")
def scans():
    config = SimulationConfig(frames=FRAMES, seed=11, sensor=SensorConfig(beams=16, columns=360))
    return list(simulate(config))


def write_velodyne_points(drive: Path, scans) -> None:
    data = drive / "velodyne_points" / "data"
    data.mkdir(parents=True)
    for k, scan in enumerate(scans):
        kitti.write_bin(data / f"{k:010d}.bin", scan.points, scan.intensity)
    start = np.datetime64("2011-09-26T13:02:25.000000000", "ns")
    stamps = [
        str(start + np.timedelta64(int(s.timestamp * 1e9), "ns")).replace("T", " ") for s in scans
    ]
    (drive / "velodyne_points" / "timestamps.txt").write_text("\n".join(stamps) + "\n")


def oxts_rows(imu_poses: np.ndarray, lat0: float = 49.0) -> list[str]:
    """OXTS lines (lat lon alt roll pitch yaw + 24 zeros) of IMU-to-world poses: the inverse
    of the devkit's Mercator projection, with the first pose at latitude ``lat0``."""
    scale = np.cos(np.deg2rad(lat0))
    y0 = scale * EARTH_RADIUS_M * np.log(np.tan(np.deg2rad(90.0 + lat0) / 2.0))
    rows = []
    for pose in imu_poses:
        x, y = pose[0, 3], pose[1, 3] - imu_poses[0, 1, 3] + y0
        lon = np.rad2deg(x / (scale * EARTH_RADIUS_M))
        lat = np.rad2deg(2.0 * np.arctan(np.exp(y / (scale * EARTH_RADIUS_M)))) - 90.0
        yaw, pitch, roll = Rotation.from_matrix(pose[:3, :3]).as_euler("ZYX")
        values = [lat, lon, pose[2, 3], roll, pitch, yaw] + [0.0] * 24
        rows.append(" ".join(f"{v:.15f}" for v in values))
    return rows


def relative(poses: np.ndarray) -> np.ndarray:
    return np.linalg.inv(poses[0]) @ poses


@pytest.fixture(scope="module")
def kitti_raw(scans, tmp_path_factory):
    date = tmp_path_factory.mktemp("raw") / "2011_09_26"
    drive = date / "2011_09_26_drive_0001_sync"
    write_velodyne_points(drive, scans)
    imu_to_velo = rigid(1)
    R, T = imu_to_velo[:3, :3], imu_to_velo[:3, 3]
    (date / "calib_imu_to_velo.txt").write_text(
        "calib_time: 25-May-2012 16:47:16\nR: "
        + " ".join(f"{v:.15e}" for v in R.reshape(-1))
        + "\nT: "
        + " ".join(f"{v:.15e}" for v in T)
        + "\n"
    )
    lidar = np.stack([s.pose for s in scans])
    (drive / "oxts" / "data").mkdir(parents=True)
    for k, row in enumerate(oxts_rows(lidar @ imu_to_velo)):
        (drive / "oxts" / "data" / f"{k:010d}.txt").write_text(row + "\n")
    return drive


def test_kitti_raw_scans_timestamps_and_oxts_poses(kitti_raw, scans):
    sequence = open_sequence(kitti_raw)
    assert sequence.format == "kitti-raw" and len(sequence) == FRAMES
    np.testing.assert_allclose(np.diff(sequence.timestamps), 0.1, atol=1e-6)
    assert sequence.timestamps[0] == pytest.approx(1317042145.0)  # 2011-09-26 13:02:25 UTC
    np.testing.assert_array_equal(sequence[2].points, scans[2].points)
    expected = relative(np.stack([s.pose for s in scans]))
    np.testing.assert_allclose(sequence.poses, expected, atol=1e-5)
    np.testing.assert_allclose(sequence[3].pose, expected[3], atol=1e-5)


def test_kitti_raw_opens_from_its_velodyne_points_folders(kitti_raw):
    for inner in (kitti_raw / "velodyne_points", kitti_raw / "velodyne_points" / "data"):
        sequence = open_sequence(inner)
        assert sequence.format == "kitti-raw" and sequence.path == kitti_raw
    result = CliRunner().invoke(
        app, ["info", str(kitti_raw / "velodyne_points" / "data"), "--json"]
    )
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info["path"] == str(kitti_raw / "velodyne_points" / "data")
    assert info["read_as"] == str(kitti_raw) and info["has_poses"] and info["scans"] == FRAMES


def test_kitti_raw_without_oxts_or_calib(kitti_raw, scans, tmp_path, caplog):
    drive = tmp_path / "2011_09_26_drive_0002_sync"
    write_velodyne_points(drive, scans)
    assert open_sequence(drive).poses is None
    (drive / "oxts" / "data").mkdir(parents=True)
    for k, row in enumerate(oxts_rows(np.stack([s.pose for s in scans]))):
        (drive / "oxts" / "data" / f"{k:010d}.txt").write_text(row + "\n")
    with caplog.at_level(logging.WARNING):
        sequence = open_sequence(drive)
    assert "no calib_imu_to_velo.txt" in caplog.text
    np.testing.assert_allclose(
        sequence.poses, relative(np.stack([s.pose for s in scans])), atol=1e-5
    )
    (drive / "velodyne_points" / "timestamps.txt").write_text("2011-09-26 13:02:25.1\nnoon\n")
    with pytest.raises(DataError, match=r"timestamps\.txt: frame 1: line 2: 'noon'"):
        open_sequence(drive)


def write_kitti360(root: Path, scans, drive: str, posed: slice = slice(None)) -> Path:
    write_velodyne_points(root / "data_3d_raw" / drive, scans)
    pose_cam0, velo_cam0 = rigid(2), rigid(3)
    (root / "calibration").mkdir(exist_ok=True)
    (root / "calibration" / "calib_cam_to_pose.txt").write_text(
        "\n".join(f"image_0{k}: {numbers(pose_cam0 if k == 0 else rigid(9))}" for k in range(4))
    )
    (root / "calibration" / "calib_cam_to_velo.txt").write_text(numbers(velo_cam0) + "\n")
    pose_velo = pose_cam0 @ np.linalg.inv(velo_cam0)
    world_pose = np.stack([s.pose for s in scans]) @ np.linalg.inv(pose_velo)
    (root / "data_poses" / drive).mkdir(parents=True)
    frames = list(range(len(scans)))[posed]
    (root / "data_poses" / drive / "poses.txt").write_text(
        "".join(f"{k} {numbers(world_pose[k])}\n" for k in frames)
    )
    return root / "data_3d_raw" / drive


def test_kitti360_drive_and_root_with_a_drive_number(scans, tmp_path):
    drive = write_kitti360(tmp_path / "KITTI-360", scans, "2013_05_28_drive_0003_sync")
    sequence = open_sequence(drive)
    assert sequence.format == "kitti-360" and len(sequence) == FRAMES
    np.testing.assert_allclose(
        sequence.poses, relative(np.stack([s.pose for s in scans])), atol=1e-6
    )
    assert open_sequence(tmp_path / "KITTI-360", sequence="3").path == drive
    with pytest.raises(
        DataError,
        match=r"a KITTI-360 root: choose a drive with --sequence "
        r"\(available: 2013_05_28_drive_0003_sync\)",
    ):
        open_sequence(tmp_path / "KITTI-360")
    with pytest.raises(DataError, match="drive '7' not found"):
        open_sequence(tmp_path / "KITTI-360", sequence="7")


def test_kitti360_poses_with_gaps_read_without_poses(scans, tmp_path, caplog):
    drive = write_kitti360(tmp_path / "K", scans, "2013_05_28_drive_0000_sync", slice(1, None))
    with caplog.at_level(logging.WARNING):
        sequence = open_sequence(drive)
    assert sequence.poses is None and len(sequence) == FRAMES
    assert "4 of 5 scans have a pose (first without: frame 0)" in caplog.text


@pytest.mark.skipif(not REAL.is_dir(), reason=f"real KITTI-360 scans not found at {REAL}")
def test_real_kitti360_scans_in_the_kitti360_layout(tmp_path):
    data = tmp_path / "KITTI-360" / "data_3d_raw" / "2013_05_28_drive_0000_sync"
    data = data / "velodyne_points" / "data"
    data.mkdir(parents=True)
    for scan in sorted(REAL.glob("*.bin")):
        (data / scan.name).symlink_to(scan)
    sequence = open_sequence(tmp_path / "KITTI-360", sequence="0")
    assert sequence.format == "kitti-360" and len(sequence) == 30 and sequence.poses is None
    sizes = [len(sequence[k]) for k in (0, 29)]
    assert all(111_883 <= n <= 122_933 for n in sizes)
    assert 0.0 <= sequence[0].intensity.min() and sequence[0].intensity.max() < 1.0
