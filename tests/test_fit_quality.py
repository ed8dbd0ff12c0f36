"""Pose uncertainty measured from the registration (issue 29 item 1): staticmap/poses/fit_quality.py,
quality_summary.py and given.py. A scan that holds every direction is told from one in a
featureless corridor or on a plane; a scan at a wrong pose is told from one at its own."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from staticmap.poses.fit_quality import FitMeter, ScanQuality
from staticmap.poses.given import check_given_poses
from staticmap.poses.pipeline import PosesConfig, resolve_config, run_odometry
from staticmap.poses.quality_summary import summarize_quality, warn_about
from tests.test_odometry_synthetic import make_loop_sequence

SENSOR = np.eye(4)
SENSOR[2, 3] = 1.5


def _sheet(u: tuple, v: tuple, place, step: float = 0.1) -> np.ndarray:
    a, b = np.meshgrid(np.arange(*u, step), np.arange(*v, step))
    return place(a.ravel(), b.ravel())


def corridor() -> np.ndarray:
    """A floor and two long walls 4 m apart: nothing fixes a step along x."""
    return np.concatenate(
        [
            _sheet((-40, 40), (-2, 2), lambda x, y: np.c_[x, y, 0 * x]),
            _sheet((-40, 40), (0, 3), lambda x, z: np.c_[x, 0 * x - 2, z]),
            _sheet((-40, 40), (0, 3), lambda x, z: np.c_[x, 0 * x + 2, z]),
        ]
    )


def room() -> np.ndarray:
    """A floor and four walls of a 20 x 12 m hall, with a pillar: every direction is held."""
    return np.concatenate(
        [
            _sheet((-10, 10), (-6, 6), lambda x, y: np.c_[x, y, 0 * x]),
            _sheet((-10, 10), (0, 3), lambda x, z: np.c_[x, 0 * x - 6, z]),
            _sheet((-10, 10), (0, 3), lambda x, z: np.c_[x, 0 * x + 6, z]),
            _sheet((-6, 6), (0, 3), lambda y, z: np.c_[0 * y - 10, y, z]),
            _sheet((-6, 6), (0, 3), lambda y, z: np.c_[0 * y + 10, y, z]),
            _sheet((2, 3), (0, 3), lambda x, z: np.c_[x, 0 * x + 1, z]),
            _sheet((1, 2), (0, 3), lambda y, z: np.c_[0 * y + 2, y, z]),
        ]
    )


def plane() -> np.ndarray:
    return _sheet((-30, 30), (-30, 30), lambda x, y: np.c_[x, y, 0 * x], step=0.15)


def _quality(world: np.ndarray, pose: np.ndarray = SENSOR, seed: int = 0) -> ScanQuality:
    """A scan of ``world`` from the sensor, measured at ``pose`` against an earlier scan."""
    rng = np.random.default_rng(seed)
    local = world - SENSOR[:3, 3]
    meter = FitMeter(voxel_size=0.4)
    meter.remember(local[::2], SENSOR)
    scan = local[1::7] + rng.normal(0, 0.01, local[1::7].shape)
    return meter.measure(scan, pose)


def test_a_well_held_scan_is_told_from_a_corridor_and_a_plane():
    held, tunnel, flat = _quality(room()), _quality(corridor()), _quality(plane())
    for quality in (held, tunnel, flat):  # every one fits: the residuals cannot tell them apart
        assert quality.inliers > 0.95 and quality.rmse < 0.02
    assert held.weakest > 0.02 and held.condition < 100
    assert tunnel.weakest < 1e-3 and tunnel.condition > 1000
    assert flat.weakest < 1e-6
    assert held.sigma < 0.002 < flat.sigma


def test_a_scan_at_a_wrong_pose_fits_poorly():
    right = _quality(room())
    off = SENSOR.copy()
    off[:3, 3] += [0.15, -0.1, 0.08]
    wrong = _quality(room(), off)
    # (the inliers' rmse stays under the inlier distance: the share of inliers tells)
    assert wrong.inliers < 0.1 < 0.9 < right.inliers and wrong.rmse > right.rmse


def test_the_summary_names_poor_and_weak_scans(caplog):
    good = ScanQuality(matched=0.8, inliers=0.95, rmse=0.015, weakest=0.1, condition=6, sigma=1e-3)
    poor = ScanQuality(matched=0.5, inliers=0.3, rmse=0.06, weakest=0.1, condition=6, sigma=4e-3)
    weak = ScanQuality(
        matched=0.8, inliers=0.95, rmse=0.015, weakest=1e-4, condition=5e3, sigma=0.05
    )
    qualities = [ScanQuality(), good, good, poor, good, weak, good]
    summary = summarize_quality(qualities)
    assert summary["judged_scans"] == 6  # the first scan has nothing to be measured against
    assert summary["poor_fit_scans"] == [3] and summary["weak_scans"] == [5]
    assert summary["rmse_max"] == pytest.approx(0.06) and summary["weakest_min"] == 1e-4
    with caplog.at_level(logging.WARNING):
        warn_about(summary, "drive", "odometry")
    assert "1 scans fit poorly at their odometry poses" in caplog.text and ": 3" in caplog.text
    assert "weakly constrained" in caplog.text and ": 5" in caplog.text
    assert summarize_quality([ScanQuality()]) == {
        "judged_scans": 0,
        "poor_fit_scans": [],
        "weak_scans": [],
    }


@pytest.fixture(scope="module")
def loop():
    sequence = make_loop_sequence(laps=0.15, step=1.0, points=4000)
    return sequence, resolve_config(PosesConfig(), sequence).odometry


def test_the_odometry_carries_each_scans_quality(loop):
    sequence, config = loop
    run = run_odometry(sequence, config, progress=False)
    assert len(run.qualities) == len(sequence)
    quality = run.registration()["quality"]
    assert quality["judged_scans"] >= len(sequence) - 2
    assert quality["poor_fit_scans"] == [] and quality["rmse_median"] < 0.05


def test_given_poses_are_checked_and_a_wrong_one_is_named(loop):
    sequence, config = loop
    poses = np.array(sequence.poses, dtype=np.float64)
    assert summarize_quality(check_given_poses(sequence, poses, config))["poor_fit_scans"] == []
    poses[6, :3, 3] += [0.3, 0.2, 0.0]
    summary = summarize_quality(check_given_poses(sequence, poses, config))
    assert 6 in summary["poor_fit_scans"]


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_the_build_checks_the_smoothed_poses_where_they_moved(loop, monkeypatch):
    from staticmap.pipeline.config import PoseSourceConfig
    from staticmap.pipeline.inputs import resolve_poses
    from staticmap.poses import pipeline

    sequence, _config = loop
    source = PoseSourceConfig(source="smoothed", chain=PosesConfig(detect_loops=False))
    registration: dict = {}
    resolve_poses(sequence, source, progress=False, registration=registration)
    assert registration["smoothed_quality"] == registration["quality"]  # nothing moved them
    estimate = pipeline.estimate_poses

    def moved(*args, **kwargs):  # the graph moves scan 6 (as a wrong closure would)
        result = estimate(*args, **kwargs)
        result.poses = np.array(result.poses)
        result.poses[6, :3, 3] += [0.3, 0.2, 0.0]
        result.graph_poses = np.array(result.graph_poses)
        result.graph_poses[6, :3, 3] += [0.3, 0.2, 0.0]
        return result

    monkeypatch.setattr(pipeline, "estimate_poses", moved)
    registration = {}
    resolve_poses(sequence, source, progress=False, registration=registration)
    assert registration["quality"]["poor_fit_scans"] == []
    assert 6 in registration["smoothed_quality"]["poor_fit_scans"]
    given = {}
    resolve_poses(sequence, PoseSourceConfig(source="ground-truth"), registration=given)
    assert given["checked_poses"] == "given" and given["quality"]["poor_fit_scans"] == []


@pytest.mark.slow  # over 7 s; the odometry's own quality test runs the same scans
def test_trajectory_json_carries_every_scans_quality(loop):
    from staticmap.poses.output import summary
    from staticmap.poses.pipeline import estimate_poses

    sequence, _config = loop
    result = estimate_poses(sequence, PosesConfig(detect_loops=False), progress=False)
    written = summary(result)
    assert len(written["scan_quality"]) == len(sequence)
    assert written["scan_quality"][0]["rmse"] is None  # nothing before the first scan
    assert written["scan_quality"][5]["rmse"] < 0.05
    assert written["registration"]["quality"]["judged_scans"] >= len(sequence) - 2
