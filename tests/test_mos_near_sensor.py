"""MOS flags near the sensor do not count where the place persists (integrator.mos_min_range,
the near guard): on low-rate drives near static structure is new in every scan and the network
takes it for motion; a mover that passes near once is still removed."""

import numpy as np

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.integrator.config import NearGuardConfig
from staticmap.integrator.near_guard import NearGuard


def wall(x: float, y0: float = -0.5) -> np.ndarray:
    """A 1 m by 1 m wall across the x axis at ``x``."""
    y, z = np.meshgrid(np.arange(y0, y0 + 1.01, 0.1), np.arange(0.2, 1.21, 0.1))
    return np.c_[np.full(y.size, x), y.ravel(), z.ravel()].astype(np.float32)


def drive(tmp_path, radius: float, late: bool = False) -> list[np.ndarray]:
    """Three scans 4 m apart along y past a barrier at x 3 (static, in every scan) and a car
    at x 3 that is there in the middle scan only; MOS flags both in every scan. Returns each
    scan's removed flags, barrier points first."""
    config = IntegratorConfig(use_free_space=False, mos_min_range=radius)
    integrator = VoxelMapIntegrator(config, tmp_path / f"{radius}{late}", mos_threshold=0.0)
    barrier = wall(3.0, y0=-0.5)
    for index, y in enumerate((-4.0, 0.0, 4.0)):
        points = barrier if index != 1 else np.r_[barrier, wall(3.0, y0=1.5)]
        log_odds = np.full(len(points), 4.0, np.float32)
        origin = np.array([0.0, y, 1.5])
        integrator.add_scan(
            index, points, origin, None if late else log_odds, timestamp=index * 0.5
        )
        if late:  # the labeler process's log-odds come after the geometry
            integrator.set_log_odds(index, log_odds)
    return [removed for _index, _chunk, removed in integrator.labelled_chunks()]


def test_flags_near_the_sensor_in_a_persistent_place_do_not_count(tmp_path):
    barrier = len(wall(3.0))
    for late in (False, True):
        scans = drive(tmp_path, 6.0, late)
        assert not any(removed[:barrier].any() for removed in scans)  # the barrier stays
        assert scans[1][barrier:].all()  # the car, there once, is removed
    assert all(removed.all() for removed in drive(tmp_path, 0.0))  # off: MOS removes both


def test_the_near_guard_counts_non_ground_hits_from_changing_viewpoints(tmp_path):
    guard = NearGuard(NearGuardConfig(), tmp_path)
    points = wall(3.0)
    for index, y in enumerate((-4.0, 0.0, 4.0)):
        ground = np.zeros(len(points), bool)
        guard.add_scan(points, np.array([0.0, y, 1.5]), index * 0.5, ground)
    assert guard.persistent(points).all()
    standstill = NearGuard(NearGuardConfig(), tmp_path / "still")
    for index in range(3):  # hit three times from one place: no travel, no viewpoint change
        standstill.add_scan(points, np.array([0.0, 0.0, 1.5]), index * 0.5, ground)
    assert not standstill.persistent(points).any()
    road = NearGuard(NearGuardConfig(), tmp_path / "road")
    for index, y in enumerate((-4.0, 0.0, 4.0)):  # ground points do not vouch for the place
        road.add_scan(points, np.array([0.0, y, 1.5]), index * 0.5, np.ones(len(points), bool))
    assert not road.persistent(points).any()
    assert IntegratorConfig().mos_min_range == 0.0  # the build derives it from the drive
