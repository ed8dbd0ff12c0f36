"""A start from standstill does not slip (issue 29, item 3; staticmap/poses/start.py).

At rest every scan draws the same rings on the road; when the car moves off and pitches, the
rings move with it, and kiss-icp's point-to-point ICP against a map of one viewpoint matched
ring to ring: on the demo drive steps of 0.09-0.48 m while the car moved 1-5.5 cm. The odometry
refines the poses of a slow start point-to-plane, and leaves a drive that starts at speed alone.
"""

from __future__ import annotations

import numpy as np
import pytest

from staticmap.poses.odometry_config import OdometryConfig
from staticmap.poses.pipeline import PosesConfig, resolve_config, run_odometry
from staticmap.poses.plane_icp import refine_point_to_plane
from staticmap.poses.planes import PlaneReference
from staticmap.poses.trajectory import relative_pose_errors
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig
from tests.test_odometry_synthetic import SyntheticSequence, make_loop_sequence, street_scene


class _Scans(list):
    path = "simulated start"

    def __init__(self, scans, poses):
        super().__init__(scans)
        self.poses = poses


@pytest.fixture(scope="module")
def start_among_movers():
    # 0.5 s at rest, then moving off (1-8.5 cm a scan), with the town's traffic around; seed 3
    # is not the demo's (42). 512 columns keep it quick.
    settings = SimulationConfig(frames=12, seed=3, sensor=SensorConfig(columns=512))
    sequence = simulate(settings)
    return _Scans(list(sequence), np.asarray(sequence.poses))


def _run(scans, **settings):
    config = resolve_config(PosesConfig(odometry=OdometryConfig(**settings)), scans).odometry
    return run_odometry(scans, config, progress=False)


def _odometry(scans, **settings):
    return _run(scans, **settings).poses


@pytest.mark.slow
def test_a_start_among_movers_has_every_step_within_five_centimetres(start_among_movers):
    truth = start_among_movers.poses
    assert np.linalg.norm(truth[-1, :3, 3] - truth[0, :3, 3]) > 0.25  # it does move off
    run = _run(start_among_movers)
    errors = relative_pose_errors(run.poses, truth)[0]
    assert errors.max() < 0.05, np.round(errors, 3)
    assert run.registration()["start_refined_scans"] == len(truth) - 1  # all but the first
    plain = relative_pose_errors(_odometry(start_among_movers, start_refine=False), truth)[0]
    assert plain.max() > 0.08, np.round(plain, 3)  # kiss-icp alone slips here


@pytest.mark.slow
def test_a_drive_that_starts_at_speed_is_left_to_kiss_icp():
    sequence = make_loop_sequence(laps=0.1, step=1.0, points=4000)
    refined = _odometry(sequence)
    plain = _odometry(sequence, start_refine=False)
    # kiss-icp's threaded sums differ in the last bits from run to run: equal up to those.
    np.testing.assert_allclose(refined, plain, rtol=0, atol=1e-12)


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_a_slow_start_in_sparse_scans_keeps_kiss_icps_poses():
    # Random samples of the scene (no rings), 4,000 a scan: few neighbourhoods are planes, the
    # planes hold the pose weakly, and the refinement (1-3 cm steps here against kiss-icp's
    # 1 mm) is not taken.
    start = make_loop_sequence(laps=0.1, step=1.0).poses[0]
    creep = np.r_[np.zeros(5), np.cumsum(np.linspace(0.01, 0.08, 7))]
    poses = np.repeat(start[None], len(creep), axis=0)
    poses[:, :3, 3] += creep[:, None] * start[:3, 0]
    sequence = SyntheticSequence(poses, street_scene(), points=4000)
    np.testing.assert_allclose(
        _odometry(sequence), _odometry(sequence, start_refine=False), rtol=0, atol=1e-12
    )


def _plane_and_boxes(rng: np.random.Generator) -> np.ndarray:
    ground = np.c_[rng.uniform(-20, 20, (6000, 2)), rng.normal(0, 0.005, 6000)]
    walls = []
    for x, y in ((6.0, 4.0), (-8.0, -5.0), (3.0, -9.0)):
        face = rng.uniform(0, 2, (800, 2))
        walls.append(np.c_[np.full(800, x), y + face[:, 0], face[:, 1]])
        walls.append(np.c_[x + face[:, 0], np.full(800, y), face[:, 1]])
    return np.concatenate([ground, *walls])


def test_point_to_plane_recovers_an_offset_and_leaves_a_plane_free_directions_alone():
    rng = np.random.default_rng(0)
    world = _plane_and_boxes(rng)
    reference = PlaneReference(world)
    offset = np.eye(4)
    offset[:3, 3] = [0.12, -0.08, 0.05]
    source = world[::3] + rng.normal(0, 0.003, (len(world[::3]), 3))
    pose, converged = refine_point_to_plane(source, offset, reference, 0.5, 0.1)
    assert converged
    np.testing.assert_allclose(pose[:3, 3], 0.0, atol=0.01)
    # The ground alone fixes height, roll and pitch; along it nothing moves the pose.
    ground = world[:6000]
    lifted = np.eye(4)
    lifted[:3, 3] = [0.3, 0.2, 0.1]
    pose, _ = refine_point_to_plane(ground[::2], lifted, PlaneReference(ground), 0.5, 0.1)
    assert abs(pose[2, 3]) < 0.01
    np.testing.assert_allclose(pose[:2, 3], [0.3, 0.2], atol=0.02)
