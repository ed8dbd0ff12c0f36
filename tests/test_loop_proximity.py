"""The proximity candidate source: revisits found from the odometry prior, in either direction,
verified by the same ICP as place recognition, counted per source; and the drift it corrects."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from staticmap.poses.graph import optimize_pose_graph
from staticmap.poses.loops.detector import LoopClosureConfig, LoopDetector
from staticmap.poses.loops.proximity import Correction, ProximityConfig, proximity_candidates
from staticmap.poses.loops.revisits import score_revisits, true_revisits
from staticmap.poses.trajectory import trajectory_error
from tests.test_odometry_synthetic import loop_trajectory, render_scan, street_scene

INV = np.linalg.inv


def _map(id_, x, travel, anchor, yaw=0.0):
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("z", yaw).as_matrix()
    pose[0, 3] = x
    return SimpleNamespace(id=id_, pose=pose, centre=pose[:3, 3], travel=travel, anchor=anchor)


def test_candidates_need_path_and_time_between_and_the_radius_grows_with_travel():
    config = ProximityConfig(radius=10.0, radius_per_m=0.05, min_travel=60.0, min_scans=50)
    maps = [_map(0, 0.0, 0.0, 0), _map(1, 18.0, 20.0, 30), _map(2, 200.0, 50.0, 60)]
    near_in_path = _map(3, 5.0, 55.0, 100)  # 55 m after map 0: neighbours, not a loop
    assert proximity_candidates(near_in_path, maps, config) == []
    after_a_lap = _map(4, 15.0, 300.0, 400)  # 15 m from map 0 and 3 m from map 1
    found = proximity_candidates(after_a_lap, maps, config)
    assert [reference.id for reference, _ in found] == [1, 0]  # nearest first
    guess = found[0][1]  # the odometry pose of map 1 seen from the query's anchor
    assert np.allclose(guess[:3, 3], [3.0, 0.0, 0.0])
    # Radius 10 + 0.05 * 280 m = 24 m reaches map 0 at 15 m; with no growth it does not.
    assert [
        r.id
        for r, _ in proximity_candidates(
            after_a_lap, maps, config.model_copy(update={"radius_per_m": 0.0})
        )
    ] == [1]


def test_a_correction_from_the_last_closure_moves_the_prior():
    config = ProximityConfig(radius=5.0, radius_per_m=0.0, min_travel=10.0, min_scans=0)
    maps = [_map(0, 0.0, 0.0, 0)]
    drifted = _map(1, 30.0, 400.0, 500)  # odometry says 30 m away; truly at map 0
    assert proximity_candidates(drifted, maps, config) == []
    shift = np.eye(4)
    shift[0, 3] = -30.0
    found = proximity_candidates(drifted, maps, config, Correction(shift, travel=380.0))
    assert [r.id for r, _ in found] == [0] and np.allclose(found[0][1], np.eye(4))
    stale = Correction(shift, travel=400.0 - config.correction_travel - 1.0)
    assert proximity_candidates(drifted, maps, config, stale) == []


def _there_and_back(step: float = 2.0) -> np.ndarray:
    """Three sides of the block counter-clockwise, then back along them in the other lane."""
    out = loop_trajectory(step=step, laps=0.62)
    back = out[::-1].copy()
    flip = np.eye(4)
    flip[:3, :3] = Rotation.from_euler("z", np.pi).as_matrix()
    flip[1, 3] = 1.6  # the oncoming lane: 1.6 m to the left of the way out, 3.2 m across
    back = back @ flip
    return np.concatenate([out, back[3:]])


def _detect(poses, scene, sources, fed=None, seed=0):
    rng = np.random.default_rng(seed)
    detector = LoopDetector(LoopClosureConfig(sources=sources), max_range=40.0)
    fed = poses if fed is None else fed
    for i, pose in enumerate(poses):
        detector.add(i, render_scan(scene, pose, rng, points=3000), fed[i])
    return detector, detector.finish()


@pytest.fixture(scope="module")
def opposite():
    poses = _there_and_back()
    return poses, street_scene(seed=0), *_detect(poses, street_scene(seed=0), "proximity")


def test_proximity_finds_the_revisit_in_the_opposite_direction(opposite):
    poses, _, detector, closures = opposite
    assert set(detector.counts) == {"proximity"}
    assert detector.counts["proximity"]["verified"] == len(closures) > 0
    revisits = true_revisits(detector.local_maps, poses, 0.4, 0.5, 60.0)
    score = score_revisits(revisits, closures, poses, max_error_m=0.3, max_error_deg=1.0)
    assert len(revisits) >= 3, "the way back overlaps the way out"
    assert score.false_closures == [] and score.recall >= 0.95, score.missed
    assert all(closure.origins == ("proximity",) for closure in closures)
    # Source and target face opposite ways: 180 degrees on a street; 90 where one anchor lies on
    # the next side of the block (the map reaches round the corner), never a same-way closure.
    yaws = [Rotation.from_matrix(c.relative_pose[:3, :3]).as_euler("zyx")[0] for c in closures]
    assert np.degrees(np.min(np.abs(yaws))) > 80 and np.degrees(np.max(np.abs(yaws))) > 170


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_both_sources_count_their_candidates_and_share_the_verification(opposite):
    poses, scene, _, proximity_only = opposite
    detector, closures = _detect(poses, scene, "both")
    assert set(detector.counts) == {"map_closures", "proximity"}
    total = sum(c["candidates"] for c in detector.counts.values())
    assert detector.candidates == total >= detector.counts["proximity"]["candidates"]
    pairs = {c.maps for c in closures}
    assert {c.maps for c in proximity_only} <= pairs  # adding a source loses no closure
    for closure in closures:
        assert set(closure.origins) <= {"map_closures", "proximity"} and closure.origins
    only_places, _ = _detect(poses[:12], scene, "map_closures")
    assert set(only_places.counts) == {"map_closures"}


@pytest.mark.slow  # about 10 s of CPU: a lap and a third of ICP-verified local maps
def test_injected_yaw_drift_is_cut_by_80_percent_by_the_closures():
    truth = loop_trajectory(step=2.0, laps=1.35)
    yaw = np.eye(4)  # 0.08 deg per 2 m: 10 deg of heading error after a lap of the block
    yaw[:3, :3] = Rotation.from_euler("z", 0.08, degrees=True).as_matrix()
    drifted = [truth[0]]
    for i in range(1, len(truth)):
        drifted.append(drifted[-1] @ yaw @ INV(truth[i - 1]) @ truth[i])
    drifted = np.stack(drifted)
    detector, closures = _detect(truth, street_scene(seed=0), "both", fed=drifted)
    result = optimize_pose_graph(drifted, closures)
    before = trajectory_error(drifted, truth).ate_rmse
    after = trajectory_error(result.poses, truth).ate_rmse
    revisits = true_revisits(detector.local_maps, truth, 0.4, 0.5, 60.0)
    score = score_revisits(revisits, result.accepted, truth)
    assert before > 1.0, "the drift must be large enough to matter"
    assert after <= 0.2 * before, (before, after, detector.counts)
    assert score.false_closures == [] and score.recall >= 0.95, (score.missed, detector.counts)
