"""The must-show checks on a simulated closed-loop drive (slow: about 470 ray-cast scans).

One pass of KISS-ICP feeds two loop detectors: one with the odometry poses, one with the
same poses carrying an injected yaw drift of 0.05 degrees per scan.
"""

from __future__ import annotations

import logging

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from staticmap.poses.graph import optimize_pose_graph
from staticmap.poses.loops.closure import Closure
from staticmap.poses.loops.detector import LoopDetector
from staticmap.poses.pipeline import PosesConfig, resolve_config, run_odometry
from staticmap.poses.trajectory import trajectory_error

pytestmark = pytest.mark.slow
log = logging.getLogger(__name__)
FRAMES = 470  # one full loop of the default town at 8 m/s is about 410 scans


@pytest.fixture(scope="module")
def drive():
    from staticmap.simulation import SimulationConfig, simulate

    sequence = simulate(SimulationConfig(frames=FRAMES, seed=0))
    config = resolve_config(PosesConfig(), sequence)
    clean = LoopDetector(config.loops, config.odometry.max_range)
    drifting = LoopDetector(config.loops, config.odometry.max_range)
    yaw = np.eye(4)
    yaw[:3, :3] = Rotation.from_euler("z", 0.05, degrees=True).as_matrix()
    drifted, previous = [], []

    def feed(frame):
        pose = (
            frame.pose
            if not drifted
            else drifted[-1] @ yaw @ np.linalg.inv(previous[-1]) @ frame.pose
        )
        clean.add(len(drifted), frame.points, frame.pose)
        drifting.add(len(drifted), frame.points, pose)
        drifted.append(pose)
        previous.append(frame.pose)

    run = run_odometry(sequence, config.odometry, feed, progress=False)
    return {
        "gt": sequence.poses,
        "config": config,
        "odometry": run.poses,
        "closures": clean.finish(),
        "drifted": np.stack(drifted),
        "drift_closures": drifting.finish(),
    }


def test_closed_loop_smoothing_is_no_worse_and_finds_a_closure(drive):
    result = optimize_pose_graph(drive["odometry"], drive["closures"], drive["config"].graph)
    before = trajectory_error(drive["odometry"], drive["gt"]).ate_rmse
    after = trajectory_error(result.poses, drive["gt"]).ate_rmse
    print(
        f"\nclosed loop: {len(result.accepted)} closures used of {len(drive['closures'])} verified;"
        f" ATE odometry {before:.3f} m, smoothed {after:.3f} m"
    )
    assert len(result.accepted) >= 1
    assert after <= before + 1e-6


def test_injected_yaw_drift_is_cut_by_80_percent(drive):
    result = optimize_pose_graph(drive["drifted"], drive["drift_closures"], drive["config"].graph)
    before = trajectory_error(drive["drifted"], drive["gt"]).ate_rmse
    after = trajectory_error(result.poses, drive["gt"]).ate_rmse
    print(
        f"\nyaw drift 0.05 deg/scan: {len(result.accepted)} closures; ATE {before:.2f} m -> "
        f"{after:.2f} m ({100 * (1 - after / before):.1f} % cut)"
    )
    assert after <= 0.2 * before


def test_a_wrong_closure_added_by_hand_moves_the_map_less_than_half_a_metre(drive):
    config = drive["config"].graph
    clean = optimize_pose_graph(drive["odometry"], drive["closures"], config)
    gt = drive["gt"]
    # Scan 100 and scan 300 are on opposite sides of the block; claim they coincide.
    wrong = Closure(300, 100, np.eye(4))
    dirty = optimize_pose_graph(drive["odometry"], drive["closures"] + [wrong], config)
    moved = trajectory_error(dirty.poses, clean.poses).ate_rmse
    # And one that passes the drift gate: the right place, 4 m off along the street.
    offset = np.eye(4)
    offset[0, 3] = 4.0
    near = Closure(300, 290, np.linalg.inv(gt[290]) @ gt[300] @ offset)
    dirty_near = optimize_pose_graph(drive["odometry"], drive["closures"] + [near], config)
    moved_near = trajectory_error(dirty_near.poses, clean.poses).ate_rmse
    print(
        f"\nwrong closures: far one moves the trajectory {moved:.3f} m, near one {moved_near:.3f} m"
    )
    assert moved < 0.5 and moved_near < 0.5
