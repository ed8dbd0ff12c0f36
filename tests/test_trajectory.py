"""ATE/RPE as evo computes them, the TUM writer and the trajectory plot."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from staticmap.io.tum import read_tum_poses, tum_timestamps, write_tum_poses
from staticmap.poses.trajectory import (
    absolute_trajectory_error,
    relative_pose_errors,
    trajectory_error,
    umeyama_alignment,
)


def _random_trajectory(n: int = 60, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    poses = [np.eye(4)]
    for _ in range(n - 1):
        step = np.eye(4)
        step[:3, :3] = Rotation.from_rotvec(rng.normal(0, 0.05, 3)).as_matrix()
        step[:3, 3] = [1.0, 0.0, 0.0] + rng.normal(0, 0.1, 3)
        poses.append(poses[-1] @ step)
    return np.stack(poses)


def _noisy(poses: np.ndarray, seed: int = 1, sigma: float = 0.2) -> np.ndarray:
    rng = np.random.default_rng(seed)
    out = poses.copy()
    for pose in out:
        pose[:3, :3] = pose[:3, :3] @ Rotation.from_rotvec(rng.normal(0, 0.02, 3)).as_matrix()
        pose[:3, 3] += rng.normal(0, sigma, 3)
    return out


def test_umeyama_recovers_a_rigid_motion_and_ate_ignores_it():
    reference = _random_trajectory()
    motion = np.eye(4)
    motion[:3, :3] = Rotation.from_euler("zyx", [40, 5, -3], degrees=True).as_matrix()
    motion[:3, 3] = [10.0, -4.0, 2.0]
    moved = motion @ reference
    found = umeyama_alignment(reference[:, :3, 3], moved[:, :3, 3])
    assert np.allclose(found, motion, atol=1e-9)
    assert absolute_trajectory_error(moved, reference).max() < 1e-9
    translation, rotation = relative_pose_errors(moved, reference)
    assert translation.max() < 1e-9 and rotation.max() < 1e-5


def test_errors_match_evo():
    evo_metrics = pytest.importorskip("evo.core.metrics")
    from evo.core.trajectory import PosePath3D

    reference = _random_trajectory()
    estimate = _noisy(reference)
    ours = trajectory_error(estimate, reference)

    ref_path, est_path = PosePath3D(poses_se3=list(reference)), PosePath3D(poses_se3=list(estimate))
    est_path.align(ref_path, correct_scale=False)
    ape = evo_metrics.APE(evo_metrics.PoseRelation.translation_part)
    ape.process_data((ref_path, est_path))
    assert ours.ate_rmse == pytest.approx(
        ape.get_statistic(evo_metrics.StatisticsType.rmse), rel=1e-9
    )

    ref_path, est_path = PosePath3D(poses_se3=list(reference)), PosePath3D(poses_se3=list(estimate))
    for relation, value in (
        (evo_metrics.PoseRelation.translation_part, ours.rpe_translation_rmse),
        (evo_metrics.PoseRelation.rotation_angle_deg, ours.rpe_rotation_rmse_deg),
    ):
        rpe = evo_metrics.RPE(
            relation, delta=1, delta_unit=evo_metrics.Unit.frames, all_pairs=False
        )
        rpe.process_data((ref_path, est_path))
        assert value == pytest.approx(rpe.get_statistic(evo_metrics.StatisticsType.rmse), rel=1e-6)


def test_mismatched_trajectories_are_refused():
    with pytest.raises(ValueError, match="both be"):
        trajectory_error(np.tile(np.eye(4), (5, 1, 1)), np.tile(np.eye(4), (6, 1, 1)))


def test_tum_round_trip_and_duplicate_timestamps(tmp_path, caplog):
    poses = _random_trajectory(10)
    stamps = np.arange(10) * 0.1 + 5.0
    write_tum_poses(tmp_path / "a.txt", stamps, poses)
    read_stamps, read_poses = read_tum_poses(tmp_path / "a.txt")
    assert np.allclose(read_stamps, stamps) and np.allclose(read_poses, poses, atol=1e-8)
    duplicated = stamps.copy()
    duplicated[4] = duplicated[3]
    assert np.allclose(tum_timestamps(duplicated), np.arange(10) / 10.0)
    assert "do not strictly increase" in caplog.text


def test_build_and_poses_stage_write_the_same_tum_file(tmp_path):
    # staticmap build and staticmap poses both write poses_tum.txt: one writer, so one format
    # and the same strictly-increasing timestamps evo needs, even from duplicated stamps.
    from staticmap.pipeline.outputs import write_poses

    poses = _random_trajectory(10)
    stamps = np.arange(10) * 0.1 + 5.0
    stamps[4] = stamps[3]
    write_poses(tmp_path, poses, stamps)
    write_tum_poses(tmp_path / "poses_stage.txt", stamps, poses)
    written = (tmp_path / "poses_tum.txt").read_text()
    assert written == (tmp_path / "poses_stage.txt").read_text()
    read_stamps, read_poses = read_tum_poses(tmp_path / "poses_tum.txt")
    assert np.all(np.diff(read_stamps) > 0) and np.allclose(read_poses, poses, atol=1e-8)


def test_plot_writes_a_png(tmp_path):
    from staticmap.poses.plot import plot_trajectories

    poses = _random_trajectory(20)
    plot_trajectories(
        tmp_path / "t.png", {"ground truth": poses, "smoothed": _noisy(poses)}, [(15, 2)]
    )
    assert (tmp_path / "t.png").read_bytes()[:4] == b"\x89PNG"
