"""Raw sweeps: per-point times over the sweep, points distorted by the ego motion as a real
unrectified sweep is, and kiss-icp's deskew (the odometry's path) undoes it."""

import numpy as np
import open3d as o3d
import pytest
from kiss_icp.preprocess import Preprocessor

from mambamos.labels import is_moving, semantic
from staticmap.simulation import SimulationConfig, simulate


def sweep_config(sweep: str, **values) -> SimulationConfig:
    # A long straight (200 m block) so the ego reaches 11-12 m/s by frame 80; no noise.
    base = {
        "frames": 81,
        "seed": 2,
        "speed": 12.0,
        "standstill": 0.0,
        "sensor": {
            "beams": 32,
            "columns": 1024,
            "max_range": 30.0,
            "sweep": sweep,
            "range_noise": 0.0,
            "dropout": 0.0,
        },
        "world": {"block_width": 200.0, "block_height": 40.0},
    }
    base.update(values)
    return SimulationConfig.model_validate(base)


@pytest.fixture(scope="module")
def raw_sequence():
    return simulate(sweep_config("raw"))


def test_per_point_times_span_the_sweep(raw_sequence):
    scan = raw_sequence[80]
    period = 1.0 / raw_sequence.config.rate_hz
    assert scan.times is not None and scan.times.shape == (len(scan.points),)
    assert scan.times.min() == pytest.approx(-period, abs=2 * period / 1024)
    assert -period / 1024 <= scan.times.max() <= 0.0
    # Clockwise from the back: the front of the car (+x) is fired halfway through the sweep.
    azimuth = np.arctan2(scan.points[:, 1], scan.points[:, 0])
    front = np.abs(azimuth) < 0.05
    assert np.allclose(scan.times[front], -period / 2, atol=0.01 * period)
    assert scan.timestamp == pytest.approx(8.0) and np.allclose(scan.pose, raw_sequence.poses[80])


def test_static_structure_is_distorted_and_kiss_icp_deskews_it(raw_sequence):
    index = 80
    scan = raw_sequence[index]
    speed = np.linalg.norm(np.diff(raw_sequence.poses[index - 1 : index + 1, :3, 3], axis=0)) * 10
    assert speed > 10.0
    static = ~is_moving(scan.labels) & (semantic(scan.labels) >= 50)  # buildings, poles, trees ...

    def off_surface(points_sensor):  # distance of the static points to the static scene's surfaces
        world = points_sensor @ scan.pose[:3, :3].T + scan.pose[:3, 3]
        query = o3d.core.Tensor(world[static].astype(np.float32))
        return raw_sequence._caster.static.compute_distance(query).numpy()

    raw = off_surface(scan.points.astype(np.float64))
    delta = np.linalg.inv(raw_sequence.poses[index - 1]) @ raw_sequence.poses[index]
    deskewed = Preprocessor(np.inf, 0.0, True, 1).preprocess(
        scan.points.astype(np.float64), scan.times, delta
    )
    fixed = off_surface(np.asarray(deskewed))
    # Up to a sweep of motion (1.2 m) off the walls raw; deskewed, the constant-velocity
    # model leaves about a centimetre.
    assert raw.mean() > 0.08 and np.percentile(raw, 90) > 0.25
    assert fixed.mean() < 0.03 and np.percentile(fixed, 90) < 0.06


def test_raw_sweep_at_rest_equals_the_snapshot():
    quiet = {
        "standstill": 5.0,
        "frames": 3,
        "traffic": {"moving_cars": 0, "pedestrians": 0, "cyclists": 0},
    }
    raw, snapshot = (
        simulate(sweep_config("raw", **quiet))[2],
        simulate(sweep_config("snapshot", **quiet))[2],
    )
    assert np.array_equal(raw.labels, snapshot.labels)
    assert np.allclose(raw.points, snapshot.points, atol=1e-4)
    assert snapshot.times is None and raw.times is not None
