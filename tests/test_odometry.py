"""Odometry: the shared range mask, deskewing, config derivation and the bad-input policy."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from staticmap.poses.odometry import Odometry, range_mask, usable_times
from staticmap.poses.odometry_config import OdometryConfig, derive_config
from staticmap.poses.pipeline import PosesConfig, resolve_config, run_odometry
from staticmap.poses.trajectory import trajectory_error
from staticmap.scan import Scan
from tests.test_odometry_synthetic import make_loop_sequence


@pytest.fixture(scope="module")
def sequence():
    return make_loop_sequence(laps=0.15, step=1.0, points=4000)


@pytest.fixture(scope="module")
def config(sequence):
    return resolve_config(PosesConfig(), sequence).odometry


def test_range_mask_keeps_finite_points_strictly_inside_the_range():
    points = np.array([[0.5, 0, 0], [3, 0, 0], [0, 10, 0], [np.nan, 1, 1], [0, 0, 40]], np.float32)
    assert range_mask(points, 1.0, 40.0).tolist() == [False, True, True, False, False]


def test_config_is_derived_from_the_data(sequence, config):
    assert config.max_range == 40.0  # the synthetic scans reach 40 m
    assert config.voxel_size == pytest.approx(0.4)
    fixed = derive_config(OdometryConfig(max_range=30.0, voxel_size=0.25), [sequence[0]])
    assert (fixed.max_range, fixed.voxel_size) == (30.0, 0.25)


def test_odometry_tracks_the_drive_and_keeps_points_one_to_one(sequence, config):
    frames = []
    run = run_odometry(sequence, config, frames.append, progress=False)
    assert run.status == ["ok"] * len(sequence)
    assert trajectory_error(run.poses, sequence.poses).ate_rmse < 0.1
    for frame in frames[:3]:
        scan = sequence[frame.index]
        assert frame.mask.shape == (len(scan),)
        # No per-point times: the kept points are exactly the masked raw points, in order.
        assert np.array_equal(frame.points, scan.points[frame.mask])


def test_deskewing_keeps_the_order_and_count_of_points(sequence, config):
    odometry = Odometry(config)
    odometry.register(sequence[0])
    odometry.register(sequence[1])  # now kiss-icp has a motion to deskew with
    scan = sequence[2]
    scan.times = np.linspace(0.0, 0.1, len(scan))
    delta = odometry.kiss.last_delta.copy()
    frame = odometry.register(scan)
    assert len(frame.points) == int(frame.mask.sum())
    moved = np.linalg.norm(frame.points - scan.points[frame.mask], axis=1)
    # Point by point, nothing moves more than one scan's motion would move it.
    angle = np.arccos(np.clip((np.trace(delta[:3, :3]) - 1) / 2, -1, 1))
    bound = np.linalg.norm(delta[:3, 3]) + angle * np.linalg.norm(scan.points[frame.mask], axis=1)
    assert moved.max() > 0 and np.all(moved <= bound + 1e-3)


def test_constant_times_are_not_used_for_deskewing(sequence, config, caplog):
    odometry = Odometry(config)
    odometry.register(sequence[0])
    scan = sequence[1]
    scan.times = np.zeros(len(scan))  # kiss-icp would abort the process on these
    assert not usable_times(scan)
    with caplog.at_level(logging.WARNING):
        frame = odometry.register(scan)
    assert "constant or invalid" in caplog.text
    assert np.array_equal(frame.points, scan.points[frame.mask])


def test_a_scan_with_too_few_points_gets_the_constant_velocity_pose(sequence, config, caplog):
    odometry = Odometry(config)
    poses = [odometry.register(sequence[i]).pose for i in range(3)]
    empty = Scan(points=sequence[3].points[:20], index=3)
    with caplog.at_level(logging.WARNING):
        frame = odometry.register(empty)
    assert frame.status == "degenerate" and "constant-velocity" in caplog.text
    expected = poses[2] @ np.linalg.inv(poses[1]) @ poses[2]
    assert np.allclose(frame.pose, expected)
    after = odometry.register(sequence[4])  # and the drive goes on
    assert after.status == "ok"
    gt = sequence.poses
    step = np.linalg.inv(gt[0]) @ gt[4]
    assert np.linalg.norm(after.pose[:3, 3] - step[:3, 3]) < 0.5


def test_a_sudden_jump_is_reported(sequence, config, caplog):
    odometry = Odometry(config)
    for i in range(4):
        odometry.register(sequence[i])
    with caplog.at_level(logging.WARNING):
        frame = odometry.register(sequence[12])  # eight scans (8 m) skipped
    assert frame.status == "jump" and "sudden jump" in caplog.text
    # The motion was extrapolated over the gap, so ICP still finds the pose.
    expected = np.linalg.inv(sequence.poses[0]) @ sequence.poses[12]
    assert np.linalg.norm(frame.pose[:3, 3] - expected[:3, 3]) < 0.5


def test_duplicate_timestamps_warn_but_run(sequence, config, caplog):
    scans = [sequence[i] for i in range(4)]
    scans[2].timestamp = scans[1].timestamp
    with caplog.at_level(logging.WARNING):
        run = _run_list(scans, config)
    assert "do not increase" in caplog.text and len(run.poses) == 4


class _ListSequence(list):
    from pathlib import Path

    path = Path("scan-list")
    format = "list"
    poses = None


def _run_list(scans, config):
    return run_odometry(_ListSequence(scans), config, progress=False)
