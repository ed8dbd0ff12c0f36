"""MOS alone removes nothing near the sensor (integrator.mos_min_range): on low-rate drives
near static structure is new in every scan and the network takes it for motion; free space
still removes what rays see through there."""

import numpy as np

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator


def wall_at(distances: list[float]) -> np.ndarray:
    """Small walls across the x axis at these distances from a sensor at the origin."""
    y, z = np.meshgrid(np.arange(-0.5, 0.51, 0.1), np.arange(0.0, 1.01, 0.1))
    return np.concatenate(
        [np.c_[np.full(y.size, d), y.ravel(), z.ravel()] for d in distances]
    ).astype(np.float32)


def removed(tmp_path, radius: float, late: bool = False) -> np.ndarray:
    points = wall_at([3.0, 8.0])
    log_odds = np.full(len(points), 4.0, np.float32)  # MOS flags both walls
    config = IntegratorConfig(use_free_space=False, mos_min_range=radius)
    integrator = VoxelMapIntegrator(config, tmp_path / f"{radius}{late}", mos_threshold=0.0)
    integrator.add_scan(0, points, np.zeros(3), None if late else log_odds)
    if late:  # the labeler process's log-odds come after the geometry
        integrator.set_log_odds(0, log_odds)
    chunk = next(integrator.labelled_chunks())
    every = chunk[2]
    assert np.array_equal(
        every,
        integrator.moving_points(
            log_odds,
            integrator.store.read(0)["voxel"],
            near=integrator.near_sensor(points, np.zeros(3)),
        ),
    )
    return every


def test_mos_flags_near_the_sensor_are_not_taken_alone(tmp_path):
    near = np.arange(len(wall_at([3.0, 8.0]))) < len(wall_at([3.0]))
    for late in (False, True):
        flagged = removed(tmp_path, 5.0, late)
        assert not flagged[near].any() and flagged[~near].all()
    assert removed(tmp_path, 0.0).all()  # off: MOS removes both walls


def test_the_range_is_from_the_scans_own_sensor(tmp_path):
    integrator = VoxelMapIntegrator(IntegratorConfig(mos_min_range=5.0), tmp_path)
    points = wall_at([3.0])
    assert integrator.near_sensor(points, np.zeros(3)).all()
    assert not integrator.near_sensor(points, np.array([-10.0, 0.0, 0.0])).any()
    assert IntegratorConfig().mos_min_range == 0.0  # the build derives it from the drive
