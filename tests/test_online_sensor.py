"""The online mapper's sensor side: the same poses (to rounding) and ground in a process as in
the caller's, its warnings and errors back in the caller."""

from __future__ import annotations

import logging

import numpy as np
import pytest

import staticmap
from staticmap.pipeline.ground import GroundConfig, derived_ground
from staticmap.pipeline.online_config import OnlineConfig
from staticmap.pipeline.online_sensor import SensorProcess, SensorSide, sensor_side
from staticmap.poses.odometry_config import OdometryConfig, derive_config
from staticmap.scan import Scan

FRAMES, BEAMS, COLUMNS = 8, 16, 360


@pytest.fixture
def scans(simulated_scans):
    return simulated_scans(FRAMES, BEAMS, COLUMNS)


def configs(scans):
    odometry = derive_config(OdometryConfig(max_num_threads=1), scans[:1])
    return odometry, derived_ground(GroundConfig(), scans[:1], samples=1)


def run(side, scans):
    results = []
    for scan in scans:
        side.submit(scan)
        results.append(side.result())
    side.close()
    return results


def test_the_process_gives_the_poses_and_ground_of_the_caller_s_process(scans):
    here = run(SensorSide(*configs(scans)), scans)
    there = run(SensorProcess(*configs(scans)), scans)
    for a, b in zip(here, there):
        # to rounding: the child's BLAS runs on one thread, the caller's may not
        np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-9)
        np.testing.assert_array_equal(a.ground, b.ground)
        np.testing.assert_array_equal(a.near, b.near)
    truth = np.linalg.inv(scans[0].pose) @ scans[-1].pose  # the process ran the odometry
    assert np.linalg.norm(there[-1].pose[:3, 3] - truth[:3, 3]) < 0.05
    assert there[0].ground.any() and len(there[0].ground) == len(scans[0].points)


def test_the_process_s_warnings_are_logged_here_and_its_errors_raised_here(scans, caplog):
    odometry, ground = configs(scans)
    side = SensorProcess(odometry, None)
    few = Scan(scans[1].points[:20], index=1, timestamp=0.1)
    with caplog.at_level(logging.WARNING, logger="staticmap"):
        run(side, [scans[0], few])
    assert any("frame 1: 20 points in range" in r.getMessage() for r in caplog.records)
    broken = SensorProcess(None, ground.model_copy(update={"sensor_height": None}))
    broken.submit(scans[0])
    with pytest.raises(ValueError, match="derive the sensor height first"):
        broken.result()
    broken.close()


def test_nothing_to_compute_needs_no_process():
    assert isinstance(sensor_side(None, None, process=True), SensorSide)


def test_the_mapper_s_poses_and_maps_do_not_depend_on_the_process(scans):
    def build(process: bool):
        config = OnlineConfig(labeler={"name": "oracle"}, online={"sensor_process": process})
        with staticmap.OnlineMapper(config) as mapper:
            for s in scans:
                mapper.add(s.points, timestamp=s.timestamp, labels=s.labels)
            mapper.close()
            return np.asarray(mapper.poses), mapper.static_map()

    poses, static = build(True)
    poses_here, static_here = build(False)
    np.testing.assert_allclose(poses, poses_here, rtol=0, atol=1e-9)
    assert static.shape == static_here.shape
    np.testing.assert_allclose(static, static_here, rtol=0, atol=1e-4)
