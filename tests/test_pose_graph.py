"""Pose graph: exactness without closures, drift removal, false closures, weak odometry."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from staticmap.poses.graph import PoseGraphConfig, optimize_pose_graph
from staticmap.poses.loops.closure import Closure
from staticmap.poses.trajectory import trajectory_error
from tests.test_odometry_synthetic import loop_trajectory

INV = np.linalg.inv


def _drifted(reference: np.ndarray, yaw_deg_per_scan: float, seed: int = 0) -> np.ndarray:
    """Odometry from the reference increments with a yaw drift and a little noise."""
    rng = np.random.default_rng(seed)
    drift = np.eye(4)
    drift[:3, :3] = Rotation.from_euler("z", yaw_deg_per_scan, degrees=True).as_matrix()
    out = [reference[0]]
    for i in range(1, len(reference)):
        noise = np.eye(4)
        noise[:3, 3] = rng.normal(0, 0.01, 3)
        out.append(out[-1] @ drift @ INV(reference[i - 1]) @ reference[i] @ noise)
    return np.stack(out)


def _revisit_closures(reference: np.ndarray, every: int = 5) -> list[Closure]:
    """Exact closures from each scan of the second lap to the nearest scan of the first."""
    positions = reference[:, :3, 3]
    lap = 50 + int(np.argmin(np.linalg.norm(positions[50:] - positions[0], axis=1)))
    return [
        Closure(j, j - lap, INV(reference[j - lap]) @ reference[j])
        for j in range(lap, len(reference), every)
    ]


@pytest.fixture(scope="module")
def loop():
    reference = loop_trajectory(step=1.0, laps=1.15)
    return reference, _drifted(reference, 0.05), _revisit_closures(reference)


def test_without_closures_the_odometry_comes_back_unchanged(loop):
    _, odometry, _ = loop
    assert np.array_equal(optimize_pose_graph(odometry, []).poses, odometry)
    # A closure that the graph rejects also leaves the odometry exactly as it was.
    wrong = Closure(200, 40, np.eye(4))
    assert np.array_equal(optimize_pose_graph(odometry, [wrong]).poses, odometry)


def test_closures_cut_injected_yaw_drift_by_80_percent(loop):
    reference, odometry, closures = loop
    result = optimize_pose_graph(odometry, closures)
    before = trajectory_error(odometry, reference).ate_rmse
    after = trajectory_error(result.poses, reference).ate_rmse
    assert len(result.accepted) == len(closures) and not result.rejected
    assert before > 1.0
    assert after < 0.2 * before


@pytest.mark.parametrize("gate", [True, False])
@pytest.mark.parametrize("kind", ["far", "near", "lookalike"])
def test_a_wrong_closure_moves_the_trajectory_by_less_than_half_a_metre(loop, gate, kind):
    reference, odometry, closures = loop
    config = PoseGraphConfig()
    if not gate:  # leave it to the robust kernel and the consistency check alone
        config = config.model_copy(
            update={"gate_translation_fraction": 10.0, "gate_rotation_deg_per_m": 10.0}
        )
    lap = closures[0].source
    shift = np.eye(4)
    shift[0, 3] = 4.0
    wrong = {
        "far": Closure(120, 40, np.eye(4)),  # two places 80 m apart said to coincide
        "near": Closure(lap + 15, 10, INV(reference[10]) @ reference[lap + 15] @ shift),
        "lookalike": Closure(lap + 20, 10, INV(reference[10]) @ reference[lap + 10]),
    }[kind]
    clean = optimize_pose_graph(odometry, closures, config)
    dirty = optimize_pose_graph(odometry, closures + [wrong], config)
    assert trajectory_error(dirty.poses, clean.poses).ate_rmse < 0.5
    assert any(c is wrong for c, _ in dirty.rejected)


def test_huber_kernel_also_recovers_the_loop(loop):
    reference, odometry, closures = loop
    poses = optimize_pose_graph(odometry, closures, PoseGraphConfig(robust_kernel="huber")).poses
    assert (
        trajectory_error(poses, reference).ate_rmse
        < 0.2 * trajectory_error(odometry, reference).ate_rmse
    )


def test_a_weak_odometry_edge_lets_a_closure_absorb_a_jump():
    reference = loop_trajectory(step=1.0, laps=1.1)
    odometry = reference.copy()
    kick = np.eye(4)
    kick[:3, 3] = [1.5, 1.5, 0.0]  # a bad ICP result at scan 100, carried on by odometry
    odometry[100:] = odometry[99] @ kick @ INV(reference[99]) @ reference[100:]
    closures = _revisit_closures(reference, every=3)
    weak = np.zeros(len(reference), bool)
    weak[100] = True
    result = optimize_pose_graph(odometry, closures, weak_scans=weak)
    assert trajectory_error(result.poses, reference).ate_rmse < 0.1
    assert not result.rejected


def test_bad_shapes_and_indices():
    with pytest.raises(ValueError, match="N, 4, 4"):
        optimize_pose_graph(np.eye(4), [])
    poses = loop_trajectory(step=2.0, laps=0.5)
    result = optimize_pose_graph(poses, [Closure(5, 500, np.eye(4))])
    assert "not in" in result.rejected[0][1]
