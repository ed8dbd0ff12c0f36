"""Registration that is checked and reseeded (staticmap/poses/seeds.py, issue 29): a first step
of several metres is found, not assumed zero, and every scan's fit is reported."""

from __future__ import annotations

import numpy as np
import pytest
from real_data import SHARED_DATA

from staticmap.datasets import open_sequence
from staticmap.pipeline.inputs import FrameRange
from staticmap.poses.pipeline import PosesConfig, estimate_poses
from staticmap.poses.seeds import HOLD_TURNS, FitScorer, seed_guesses, seed_offsets
from staticmap.poses.trajectory import trajectory_error


def test_the_fit_is_the_share_of_points_near_the_previous_scan():
    rng = np.random.default_rng(0)
    points = rng.uniform(-20, 20, (2000, 3))
    scorer = FitScorer(radius=0.3)
    assert not scorer.ready and np.isnan(scorer.fit(points, np.eye(4)))
    scorer.remember(points, np.eye(4))
    assert scorer.fit(points, np.eye(4)) == 1.0
    shifted = np.eye(4)
    shifted[0, 3] = 5.0  # five metres off: almost nothing lands near a point of the last scan
    assert scorer.fit(points, shifted) < 0.1


def test_the_seeds_are_rigid_steps_along_both_horizontal_axes_and_turns():
    offsets = seed_offsets()
    assert len(offsets) == 24
    for offset in offsets:
        np.testing.assert_allclose(offset[:3, :3] @ offset[:3, :3].T, np.eye(3), atol=1e-12)
        assert offset[2, 3] == 0.0
    steps = np.array([offset[:2, 3] for offset in offsets])
    assert (steps[:, 0] > 5).any() and (steps[:, 1] > 5).any() and (steps[:, 1] < -5).any()


def test_the_guesses_also_start_from_the_previous_pose_turned_far():
    previous, prediction = np.eye(4), np.eye(4)
    prediction[:3, 3] = [4.0, 0.0, 0.0]
    guesses = seed_guesses(previous, prediction)
    assert len(guesses) == len(seed_offsets()) + 1 + len(HOLD_TURNS)
    held = [g for g in guesses if np.allclose(g[:3, 3], 0.0)]  # from the previous pose
    turns = sorted(np.degrees(np.arctan2(g[1, 0], g[0, 0])) for g in held)
    assert (
        min(turns) <= -90 + 1e-9 and max(turns) >= 90 - 1e-9 and any(abs(t) < 1e-9 for t in turns)
    )


def _simulated_drive(name: str, frames: int):
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    from check_hard_motion import simulated

    return simulated(name, frames, columns=512)


@pytest.mark.slow  # about 40 s: simulated scans and 3 reseeded reversals
@pytest.mark.parametrize("drive", ["handheld", "street"])
def test_hard_motion_at_2hz_is_followed(drive):
    # handheld: swept 20-45 degrees between scans, the sweep reversing every 6 scans (the
    # prediction then off by up to 90 degrees); street: 10 m/s from the first scan (5 m steps)
    sequence = _simulated_drive(drive, 14)
    result = estimate_poses(sequence, PosesConfig(detect_loops=False), progress=False)
    error = trajectory_error(result.poses, sequence.poses)
    assert error.ate_rmse < 0.05 and error.ate_max < 0.10, error
    registration = result.odometry.registration()
    assert registration["poor_scans"] == [] and 1 in registration["reseeded_scans"]
    if drive == "handheld":
        assert {7, 13} <= set(registration["reseeded_scans"])  # the reversals


@pytest.mark.slow
def test_a_keyframe_drive_taken_at_speed_starts_with_its_real_first_step():
    path = SHARED_DATA / "nuscenes_0002"
    if not (path / "velodyne").is_dir():
        pytest.skip(f"real nuScenes scans not found at {path} (set STATICMAP_SHARED_DATA)")
    # Every third 2 Hz keyframe: 1.5 s and 6-13 m between scans, the first step included. From
    # the constant-velocity prediction alone (no motion at the second scan) the odometry stayed
    # near zero and never started: 30.5 m rmse.
    view = FrameRange(open_sequence(path), range(0, 40, 3))
    result = estimate_poses(view, PosesConfig(detect_loops=False), progress=False)
    error = trajectory_error(result.odometry.poses, view.poses)
    assert error.ate_rmse < 0.3, error
    registration = result.odometry.registration()
    assert 1 in registration["reseeded_scans"]  # the first step came from a seed
    assert registration["poor_scans"] == [] and registration["fit_median"] > 0.25
