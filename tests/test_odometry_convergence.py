"""A registration that did not converge is named (issue 29 item 4): staticmap/poses/convergence.py."""

from __future__ import annotations

import logging

import numpy as np
import pytest
from kiss_icp.registration import Registration

from staticmap.poses.convergence import ConvergenceCheck
from staticmap.poses.odometry import Odometry
from staticmap.poses.pipeline import PosesConfig, resolve_config
from tests.test_odometry_synthetic import make_loop_sequence, street_scene


@pytest.fixture(scope="module")
def loop():
    sequence = make_loop_sequence(laps=0.1, step=1.0, points=4000)
    return sequence, resolve_config(PosesConfig(), sequence).odometry


def test_a_settled_pose_converged_and_one_left_on_the_way_did_not(loop):
    _sequence, config = loop
    odometry = Odometry(config)
    world = street_scene()
    points = world[np.linalg.norm(world[:, :2] - [40.0, 0.0], axis=1) < 30] - [40.0, 0.0, 0.0]
    odometry.kiss.local_map.update(points, np.eye(4))
    check = ConvergenceCheck(criterion=1e-4)
    source, _ = odometry.kiss.voxelize(points)
    assert check.converged(source, odometry.kiss.local_map, np.eye(4), sigma=0.5)
    off = np.eye(4)
    off[:3, 3] = [0.4, -0.3, 0.0]
    assert not check.converged(source, odometry.kiss.local_map, off, sigma=0.5)


@pytest.mark.slow
def test_scans_whose_icp_stopped_early_are_named(loop, caplog):
    sequence, config = loop
    odometry = Odometry(config)
    # ICP allowed one iteration: it stops on the way from the prediction to the pose.
    odometry.kiss.registration = Registration(max_num_iterations=1, convergence_criterion=1e-4)
    with caplog.at_level(logging.WARNING):
        frames = [odometry.register(scan) for scan in sequence]
    unconverged = [k for k, frame in enumerate(frames) if not frame.converged]
    assert len(unconverged) > len(sequence) // 2
    assert all(frames[k].status != "ok" for k in unconverged)  # a weak factor in the graph
    assert f"frame {sequence[unconverged[0]].index}: registration did not converge" in caplog.text
    ordinary = Odometry(config)
    assert all(ordinary.register(scan).converged for scan in sequence)
