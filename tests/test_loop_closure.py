"""Loop closures: place recognition finds revisits, ICP and overlap verify them, and places
that only look alike are kept out of the trajectory."""

from __future__ import annotations

import numpy as np
import pytest

from staticmap.poses.graph import optimize_pose_graph
from staticmap.poses.loops.closure import LocalMap
from staticmap.poses.loops.detector import LoopClosureConfig, LoopDetector
from staticmap.poses.loops.verify import ground_height, verify_candidate, voxel_overlap
from staticmap.poses.trajectory import rotation_angle_deg
from tests.test_odometry_synthetic import loop_trajectory, render_scan, street_scene

INV = np.linalg.inv


@pytest.fixture(scope="module")
def world():
    return street_scene(seed=0), loop_trajectory(step=1.0, laps=1.2)


def _local_map(scene, poses, anchor, count, id_, rng, voxel=0.5):
    from map_closures.voxel_map import VoxelMap

    voxels = VoxelMap(voxel, 100.0)
    for i in range(anchor, anchor + count):
        voxels.integrate_frame(
            render_scan(scene, poses[i], rng, points=3000), INV(poses[anchor]) @ poses[i]
        )
    points = voxels.point_cloud()
    return LocalMap(
        id_, anchor, (anchor, anchor + count - 1), points.astype(np.float32), ground_height(points)
    )


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_the_detector_finds_verified_revisits_with_accurate_poses(world):
    scene, poses = world
    rng = np.random.default_rng(0)
    detector = LoopDetector(LoopClosureConfig(), max_range=40.0)
    for i, pose in enumerate(poses):
        detector.add(i, render_scan(scene, pose, rng, points=3000), pose)
    closures = detector.finish()
    assert len(detector.local_maps) >= 10
    assert closures, "a revisit must give at least one verified closure"
    for closure in closures:
        truth = INV(poses[closure.target]) @ poses[closure.source]
        error = INV(truth) @ closure.relative_pose
        assert np.linalg.norm(error[:3, 3]) < 0.3 and rotation_angle_deg(error[:3, :3]) < 1.0
        assert closure.overlap >= 0.4 and closure.origins
        if "map_closures" in closure.origins:
            assert closure.inliers >= 5
    counts = detector.counts
    assert counts["proximity"]["verified"] >= 1 and counts["map_closures"]["verified"] >= 1


def test_verification_rejects_a_candidate_between_different_places(world):
    scene, poses = world
    rng = np.random.default_rng(1)
    a = _local_map(scene, poses, 10, 8, 0, rng)
    b = _local_map(scene, poses, 120, 8, 1, rng)
    guess = INV(poses[120]) @ poses[10]  # what a confused place recognizer would claim
    guess[:2, 3] += [6.0, -4.0]
    assert verify_candidate(a, b, guess, LoopClosureConfig()) is None
    same = _local_map(scene, poses, 12, 8, 2, rng)
    closure = verify_candidate(a, same, INV(poses[12]) @ poses[10], LoopClosureConfig())
    assert closure is not None and (closure.source, closure.target) == (12, 10)


def test_places_that_look_alike_pass_geometry_but_the_graph_rejects_them(world):
    scene, poses = world
    twin = np.eye(4)
    twin[0, 3] = 250.0  # an identical copy of the town 250 m further east
    twins = np.concatenate([scene, scene + twin[:3, 3]])
    rng = np.random.default_rng(2)
    here = _local_map(twins, poses, 30, 8, 0, rng)
    there = _local_map(twins, twin @ poses, 30, 8, 1, rng)
    closure = verify_candidate(here, there, np.eye(4), LoopClosureConfig())
    assert closure is not None, "the two places are geometrically identical"
    # Odometry drove from here to there: 250 m along x, in 250 scans.
    drive = np.tile(poses[30], (251, 1, 1))
    drive[:, 0, 3] += np.linspace(0.0, 250.0, 251)
    closure.source, closure.target = 250, 0
    result = optimize_pose_graph(drive, [closure])
    assert result.rejected and not result.accepted
    assert np.array_equal(result.poses, drive)


def test_overlap_and_ground_helpers():
    grid = np.stack(np.meshgrid(np.arange(10.0), np.arange(10.0), [0.0]), -1).reshape(-1, 3)
    assert voxel_overlap(grid, grid + [0.1, 0.1, 0.0], 1.0) == pytest.approx(1.0)
    assert voxel_overlap(grid, grid + [50.0, 0.0, 0.0], 1.0) == 0.0
    assert ground_height(grid - [5.0, 5.0, 1.7]) == pytest.approx(-1.7)
