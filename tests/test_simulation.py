import numpy as np
import pytest

from mambamos.labels import is_moving, semantic
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.road import RoadLoop


@pytest.fixture(scope="module")
def small_sequence():
    config = SimulationConfig(frames=80, seed=3)
    config.sensor.beams, config.sensor.columns = 32, 512
    return simulate(config)


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_deterministic_for_a_seed(small_sequence):
    again = simulate(small_sequence.config)
    for index in (0, 6):
        a, b = small_sequence[index], again[index]
        assert np.array_equal(a.points, b.points) and np.array_equal(a.labels, b.labels)
        assert np.array_equal(a.intensity, b.intensity)
    other = simulate(small_sequence.config.model_copy(update={"seed": 4}))
    assert not np.array_equal(other[5].points[:100], small_sequence[5].points[:100])


def test_scan_contents(small_sequence):
    scan = small_sequence[12]
    assert scan.points.dtype == np.float32 and scan.points.shape[1] == 3
    ranges = np.linalg.norm(scan.points, axis=1)
    config = small_sequence.config.sensor
    assert ranges.min() > config.min_range and ranges.max() < config.max_range
    assert 0.0 <= scan.intensity.min() and scan.intensity.max() <= 1.0
    classes = set(np.unique(semantic(scan.labels)).tolist())
    assert {40, 48, 50}.issubset(classes)  # road, sidewalk, buildings
    assert scan.timestamp == pytest.approx(1.2)
    assert np.allclose(scan.pose, small_sequence.poses[12])


def test_moving_and_movable_classes_over_the_sequence(small_sequence):
    labels = np.concatenate([small_sequence[i].labels for i in range(40, 80, 4)])
    classes = set(np.unique(semantic(labels)).tolist())
    assert 252 in classes and (254 in classes or 253 in classes)  # moving car, person/cyclist
    assert 10 in classes  # parked cars are static instances of a movable class
    fraction = is_moving(labels).mean()
    assert 0.005 < fraction < 0.15
    instances = labels >> 16
    assert (instances[is_moving(labels)] > 0).all()


def test_starts_from_standstill_with_body_motion(small_sequence):
    positions = small_sequence.poses[:, :3, 3]
    steps = np.linalg.norm(np.diff(positions[:, :2], axis=0), axis=1)
    assert steps[:4].max() < 0.05  # standing still for the first 0.5 s
    assert steps[-1] > steps[10] > 0.05  # then speeding up
    # Pitch and roll vary (terrain and body motion); height is not constant.
    rotations = small_sequence.poses[:, :3, :3]
    pitch = np.arcsin(-rotations[:, 2, 0])
    roll = np.arctan2(rotations[:, 2, 1], rotations[:, 2, 2])
    assert np.ptp(pitch) > np.deg2rad(0.1) and np.ptp(roll) > np.deg2rad(0.05)
    assert np.ptp(positions[:, 2]) > 0.01


def test_loop_is_closed():
    loop = RoadLoop(90, 60, 16)
    assert loop.length == pytest.approx(2 * (58 + 28) + 2 * np.pi * 16, rel=1e-3)
    start, _ = loop.frame(0.0)
    end, _ = loop.frame(loop.length - 1e-6)
    assert np.linalg.norm(start - end) < 0.1
    xy, _ = loop.frame(np.array([5.0, 60.0]), -1.6)
    assert np.allclose(loop.lateral_offset(xy), -1.6, atol=0.05)


def test_index_out_of_range(small_sequence):
    with pytest.raises(IndexError, match="scan 80 out of range"):
        small_sequence[80]


def test_a_handheld_sensor_walks_and_sweeps_to_and_fro():
    from staticmap.simulation import SimulationConfig

    config = SimulationConfig(frames=24, seed=51, rate_hz=2.0, speed=5.0, carry="handheld")
    poses = simulate(config).poses  # poses come with the sequence; no scan is cast here
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    assert steps.max() < 1.02  # walking pace (speed capped at 2 m/s) at 2 Hz, slopes aside
    yaw = np.degrees(np.arctan2(poses[:, 1, 0], poses[:, 0, 0]))
    turns = (np.diff(yaw) + 180) % 360 - 180
    assert 10 <= np.median(np.abs(turns)) <= 45 and np.abs(turns).max() <= 45.5
    assert (turns > 0).any() and (turns < 0).any()  # to and fro
    tilt = np.degrees(np.arcsin(np.abs(poses[:, 2, :2]))).max()
    assert 1.0 < tilt <= 8.5


def test_a_drive_under_way_moves_from_the_first_scan():
    from staticmap.simulation import SimulationConfig

    config = SimulationConfig(frames=4, seed=52, rate_hz=2.0, speed=10.0, start_speed=10.0)
    first_step = np.linalg.norm(np.diff(simulate(config).poses[:2, :3, 3], axis=0))
    assert 4.5 < first_step < 5.02  # 10 m/s for half a second, no standstill
