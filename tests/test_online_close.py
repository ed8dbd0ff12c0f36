"""OnlineMapper.close(): the whole drive's settings, refined odometry poses, every scan again."""

from __future__ import annotations

import numpy as np
import pytest
from test_online_mapper import feed

import staticmap
from staticmap.pipeline.online_close import StoredScans
from staticmap.pipeline.online_config import OnlineConfig

FRAMES, BEAMS, COLUMNS = 8, 16, 360


@pytest.fixture
def scans(simulated_scans):
    return simulated_scans(FRAMES, BEAMS, COLUMNS)


def drive(scans, poses: bool, **online):
    config = OnlineConfig(labeler={"name": "oracle"}, online=online)
    mapper = staticmap.OnlineMapper(config, weights=None)
    feed(mapper, scans, poses)
    return mapper


def translation_error(mapper, scans) -> np.ndarray:
    """Each scan's position error (m) against the simulator's, relative to the first scan."""
    first = np.linalg.inv(scans[0].pose)
    truth = np.array([(first @ s.pose)[:3, 3] for s in scans])
    start = np.linalg.inv(mapper.pose(0))
    estimate = np.array([(start @ mapper.pose(k))[:3, 3] for k in range(len(scans))])
    return np.linalg.norm(estimate - truth, axis=1)


def test_close_refines_odometry_poses_and_integrates_every_scan_again(scans):
    with drive(scans, poses=False) as mapper:
        mapper.raw_map()  # the newest scan integrated
        stored = mapper.integrator.stored_points
        before = translation_error(mapper, scans)
        mapper.close()
        after = translation_error(mapper, scans)
        closing = mapper.closing
        assert closing["refined"] and closing["refinement"]["residual_after_cm"] > 0
        assert closing["facts"]["beam_spacing_deg"] > 0
        assert len(mapper.integrator.scans) == FRAMES
        assert abs(mapper.integrator.stored_points - stored) < 0.1 * stored
        assert after.max() < before.max()  # nearer the simulator's poses than the odometry
        # every kept point's intensity is the input's, also where the cap kept other points
        for index in (0, FRAMES - 1):
            data = mapper.integrator.store.read(index)
            keep = np.linalg.norm(scans[index].points, axis=1) > 1.0  # the min-range crop
            np.testing.assert_array_equal(
                data["intensity"], scans[index].intensity[keep][data["kept"]]
            )
        assert len(mapper.static_map()) < len(mapper.raw_map())


def test_close_keeps_given_poses_and_takes_the_drive_s_settings(scans):
    with drive(scans, poses=True) as mapper:
        mapper.raw_map()  # the newest scan integrated
        view = StoredScans(mapper.integrator, mapper.poses, mapper.timestamps)
        assert len(view) == FRAMES  # the stored scans read back in the sensor frame
        keep = np.linalg.norm(scans[3].points, axis=1) > 1.0
        np.testing.assert_allclose(view[3].points, scans[3].points[keep], atol=1e-3)
        mapper.close()
        assert not mapper.closing["refined"]
        assert mapper.closing["pose_change_cm"]["max"] == 0.0
        for k in (0, 5):
            np.testing.assert_allclose(mapper.pose(k), scans[k].pose, atol=1e-6)
        facts = mapper.closing["facts"]
        assert facts["scan_period_s"] == pytest.approx(scans[1].timestamp - scans[0].timestamp)
        assert facts["travel_per_scan_m"] == 0.0  # this sensor stands still
        assert mapper.config.integrator.ground.mos_margin == 0.0  # the oracle's, as build
