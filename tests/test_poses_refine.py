"""Scan-to-map refinement (staticmap.poses.refine): perturbed poses come back towards the truth."""

import numpy as np
import pytest

from staticmap.poses.plane_icp import increment
from staticmap.poses.refine import NeighbourPlanes, RefineConfig, refine_poses

FRAMES = 8  # the drive test_datasets_ouster simulates (shared per session)


def _relative_errors(poses: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """Per scan, metres: the position error after putting the first pose on the truth's."""
    aligned = np.einsum("ij,njk->nik", truth[0] @ np.linalg.inv(poses[0]), poses)
    return np.linalg.norm(aligned[:, :3, 3] - truth[:, :3, 3], axis=1)


@pytest.fixture(scope="module")
def drive(simulated_scans):
    from kiss_icp.voxelization import voxel_down_sample

    scans = simulated_scans(FRAMES, 64, 512)
    clouds = [voxel_down_sample(np.asarray(s.points, np.float64), 0.3) for s in scans]
    return clouds, np.stack([s.pose for s in scans])


def test_refinement_brings_perturbed_poses_back(drive):
    clouds, truth = drive
    rng = np.random.default_rng(3)
    noisy = truth.copy()
    for i in range(1, len(noisy)):  # 4 cm and 0.3 degrees of error per scan, the first exact
        step = np.r_[rng.normal(0, 0.04, 3), np.deg2rad(rng.normal(0, 0.3, 3))]
        noisy[i] = increment(step) @ truth[i]
    result = refine_poses(clouds, noisy, RefineConfig(neighbours=3, rounds=3))
    before, after = _relative_errors(noisy, truth), _relative_errors(result.poses, truth)
    assert np.sqrt(np.mean(after**2)) < 0.4 * np.sqrt(np.mean(before**2))
    assert result.residual_after_cm < result.residual_before_cm
    assert np.allclose(result.poses[0], noisy[0])  # the gauge: the first scan does not move
    assert len(result.correction_cm) == FRAMES and result.as_dict()["seconds"] >= 0


def test_exact_poses_stay_put(drive):
    clouds, truth = drive
    result = refine_poses(clouds, truth, RefineConfig(neighbours=3, rounds=1))
    assert _relative_errors(result.poses, truth).max() < 0.01


def test_a_scan_never_matches_its_own_points():
    # two planes in one row of voxels, 0.1 m and 0.3 m high: scan 0 finds scan 1's plane only
    axis = np.arange(0.05, 5, 0.1)
    grid = np.stack(np.meshgrid(axis, axis), -1).reshape(-1, 2)
    low, high = np.c_[grid, np.full(len(grid), 0.1)], np.c_[grid, np.full(len(grid), 0.3)]
    planes = NeighbourPlanes.of_clouds([low, high], [0, 1], voxel=0.5)
    matches = planes.without(0).match(low, np.eye(4), max_distance=0.5)
    assert matches.matched.all()
    assert np.allclose(matches.centroids[:, 2], 0.3)
    assert np.allclose(np.abs(matches.residuals), 0.2)
    mixed = NeighbourPlanes.of_clouds([low, high], [0, 1], voxel=0.5).match(low, np.eye(4), 0.5)
    assert not mixed.matched.any()  # both planes in one voxel: no plane


@pytest.mark.slow  # over 7 s; test_poses_cli's command test checks the chain's refinement
def test_the_poses_chain_refines_when_asked():
    from staticmap.poses.output import summary
    from staticmap.poses.pipeline import PosesConfig, estimate_poses
    from staticmap.poses.trajectory import trajectory_error
    from tests.test_odometry_synthetic import make_loop_sequence

    sequence = make_loop_sequence(laps=0.15, step=1.0, points=4000)
    config = PosesConfig(detect_loops=False, refine={"reference_voxel": 0.2})  # on by default
    refined = estimate_poses(sequence, config, progress=False)
    report = summary(refined)["refinement"]
    assert report["residual_after_cm"] <= report["residual_before_cm"]
    assert refined.seconds["refine"] > 0
    truth = np.asarray(sequence.poses)
    before = trajectory_error(refined.graph_poses, truth).ate_rmse  # the chain without it
    assert trajectory_error(refined.poses, truth).ate_rmse <= before + 0.005


def test_tight_refined_poses_take_the_ground_truth_tolerance():
    from staticmap.integrator.config import IntegratorConfig

    config = IntegratorConfig(pose_error=1, estimated_pose_error=2)  # 0.75 cm
    assert config.for_pose_source("ground-truth").pose_error == 1
    assert config.for_pose_source("smoothed").pose_error == 2  # not refined
    assert config.for_pose_source("smoothed", residual_cm=0.4).pose_error == 1
    assert config.for_pose_source("smoothed", residual_cm=0.95).pose_error == 2
    # given poses that poses.refine_given refined follow their residual too
    assert config.for_pose_source("ground-truth", residual_cm=1.04).pose_error == 2
    assert config.for_pose_source("ground-truth", residual_cm=0.4).pose_error == 1


def test_closed_form_plane_axes_agree_with_eigh():
    from staticmap.poses.planes import plane_axes

    rng = np.random.default_rng(5)
    # flat patches in random orientations, and general covariances
    patches = rng.normal(size=(500, 12, 3)) * [1.0, 0.5, 0.01]
    turns = np.linalg.qr(rng.normal(size=(500, 3, 3)))[0]
    patches = np.einsum("mij,mkj->mki", turns, patches)
    spread = patches - patches.mean(axis=1, keepdims=True)
    general = rng.normal(size=(500, 3, 3))
    for covariance in (np.einsum("mki,mkj->mij", spread, spread) / 12, general @ general.mT):
        expected_values, expected_axes = np.linalg.eigh(covariance)
        values, axes = plane_axes(covariance)
        assert np.allclose(values, expected_values, atol=1e-12 * np.abs(expected_values).max())
        assert np.allclose(np.abs(np.einsum("mi,mi->m", axes, expected_axes[:, :, 0])), 1.0)
    values, axes = plane_axes(np.zeros((1, 3, 3)))  # an empty voxel: no NaN
    assert np.all(np.isfinite(values)) and np.allclose(np.linalg.norm(axes, axis=1), 1.0)


def test_a_map_of_moments_is_the_map_of_its_clouds():
    from staticmap.poses.refine import scan_moments

    rng = np.random.default_rng(2)
    clouds = [rng.uniform(-3, 3, (2000, 3)) * [1, 1, 0.05] for _ in range(3)]
    direct = NeighbourPlanes.of_clouds(clouds, [4, 5, 6], voxel=0.5)
    merged = NeighbourPlanes({i: scan_moments(c, 0.5) for i, c in zip([4, 5, 6], clouds)}, 0.5)
    assert np.array_equal(direct.keys, merged.keys) and np.allclose(direct.stats, merged.stats)
    assert direct.stats[:, 0].sum() == 6000
    # scan 5 seen without its own points: other centroids than with them
    alone = direct.without(5).match(clouds[1], np.eye(4), 0.5)
    with_own = direct.match(clouds[1], np.eye(4), 0.5)
    both = alone.matched & with_own.matched
    assert both.any()
    assert not np.allclose(
        alone.centroids[both[alone.matched]], with_own.centroids[both[with_own.matched]]
    )


def test_a_scan_that_cannot_fit_is_named(drive, caplog):
    clouds, truth = drive
    broken = truth.copy()
    broken[5, :3, :3] = broken[5, :3, :3] @ increment(np.r_[0, 0, 0, 0, np.pi / 2, 0])[:3, :3]
    with caplog.at_level("WARNING", logger="staticmap.poses.refine"):
        result = refine_poses(clouds, broken, RefineConfig(neighbours=3, coarse_rounds=1))
    assert result.poor_scans == [5]
    assert "fit the others poorly" in caplog.text and caplog.text.rstrip().endswith(": 5")
    report = result.as_dict()
    assert report["poor_scans"] == [5] and len(report["scan_residual_cm"]) == FRAMES


class _Drive(list):
    """Scans with poses, as a reader gives them."""

    def __init__(self, scans, poses):
        super().__init__(scans)
        self.poses, self.path = poses, "simulated"


def test_given_poses_are_refined_only_where_that_tightens_them(simulated_scans):
    from staticmap.pipeline.config import PoseSourceConfig
    from staticmap.pipeline.inputs import refined_given

    scans = simulated_scans(FRAMES, 64, 512)
    truth = np.stack([s.pose for s in scans])
    config = PoseSourceConfig(source="ground-truth", refine_given=True)
    kept, report = refined_given(_Drive(scans, truth), truth, config)
    assert not report["applied"] and np.array_equal(kept, truth)  # exact: as given
    rng = np.random.default_rng(4)
    loose = truth.copy()
    for i in range(1, len(loose)):  # 5 cm and 0.3 degrees off, as a GNSS/INS trajectory
        loose[i] = (
            increment(np.r_[rng.normal(0, 0.05, 3), np.deg2rad(rng.normal(0, 0.3, 3))]) @ truth[i]
        )
    refined, report = refined_given(_Drive(scans, loose), loose, config)
    assert report["applied"] and report["residual_after_cm"] < 0.8 * report["residual_before_cm"]
    assert _relative_errors(refined, truth).mean() < 0.5 * _relative_errors(loose, truth).mean()
