"""Loop closing in rounds: after the first pose-graph solve, proximity candidates are proposed
again from the smoothed poses, and revisits whose odometry prior was too far off are closed."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from staticmap.poses.graph import optimize_pose_graph
from staticmap.poses.loop_passes import close_loops, moved_enough, placed_maps
from staticmap.poses.loops.closure import LocalMap
from staticmap.poses.loops.detector import LoopClosureConfig, LoopDetector
from staticmap.poses.loops.revisits import score_revisits, true_revisits
from staticmap.poses.trajectory import trajectory_error
from tests.test_loop_proximity import INV, _detect
from tests.test_odometry_synthetic import loop_trajectory, street_scene


def _pose(x: float = 0.0, yaw_deg: float = 0.0) -> np.ndarray:
    pose = np.eye(4)
    pose[:3, :3] = Rotation.from_euler("z", yaw_deg, degrees=True).as_matrix()
    pose[0, 3] = x
    return pose


def test_a_pair_is_retried_only_when_its_guess_moved():
    tried = [_pose(5.0)]
    assert not moved_enough(_pose(5.3), tried, shift=0.5, turn_deg=1.0)
    assert not moved_enough(_pose(5.0, 0.8), tried, shift=0.5, turn_deg=1.0)
    assert moved_enough(_pose(6.0), tried, shift=0.5, turn_deg=1.0)
    assert moved_enough(_pose(5.0, 3.0), tried, shift=0.5, turn_deg=1.0)
    assert moved_enough(_pose(5.0), [], shift=0.5, turn_deg=1.0)


def test_maps_are_re_placed_by_the_smoothed_poses():
    detector = LoopDetector(LoopClosureConfig(sources="proximity"), max_range=40.0)
    detector.local_maps = [
        LocalMap(0, 0, (0, 2), np.zeros((1, 3), np.float32)),
        LocalMap(1, 3, (3, 4), np.zeros((1, 3), np.float32)),
    ]
    poses = np.stack([_pose(float(x)) for x in range(5)])
    placed = placed_maps(detector, poses)
    assert np.allclose(placed[1].pose, poses[3]) and np.allclose(placed[1].centre, [3.5, 0, 0])
    assert np.allclose(placed[0].centre, [1.0, 0, 0])
    assert placed[1].points is detector.local_maps[1].points  # no copy of the points


def test_without_the_proximity_source_there_is_one_round():
    detector = LoopDetector(LoopClosureConfig(sources="map_closures"), max_range=40.0)
    poses = np.stack([_pose(float(x)) for x in range(5)])
    result = close_loops(poses, detector)
    assert detector.rounds == [0] and np.allclose(result.poses, poses)


@pytest.mark.slow  # about 20 s of CPU: a lap and a third of ICP-verified local maps
def test_a_second_round_closes_the_revisits_the_drifted_prior_missed():
    truth = loop_trajectory(step=2.0, laps=1.35)
    yaw = _pose(yaw_deg=0.16)  # 0.16 deg per 2 m: 20 deg of heading error after a lap
    drifted = [truth[0]]
    for i in range(1, len(truth)):
        drifted.append(drifted[-1] @ yaw @ INV(truth[i - 1]) @ truth[i])
    drifted = np.stack(drifted)
    detector, closures = _detect(truth, street_scene(seed=0), "both", fed=drifted)
    revisits = true_revisits(detector.local_maps, truth, 0.4, 0.5, 60.0)
    first = score_revisits(revisits, optimize_pose_graph(drifted, list(closures)).accepted, truth)
    assert first.recall < 0.95, "the drift must be large enough to defeat the first round"
    result = close_loops(drifted, detector)
    score = score_revisits(revisits, result.accepted, truth)
    assert len(detector.rounds) >= 2 and detector.rounds[1] > 0, detector.rounds
    assert score.false_closures == [] and score.recall >= 0.95, (score.missed, detector.rounds)
    before = trajectory_error(drifted, truth).ate_rmse
    assert trajectory_error(result.poses, truth).ate_rmse <= 0.2 * before
