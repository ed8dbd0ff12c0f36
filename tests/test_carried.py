"""Ground points a flagged mover stands on need only the plain MOS threshold (integrator.carried):
the wheels and feet the segmenter takes for ground leave the map, the road beside them stays."""

import numpy as np

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.integrator.carried import carried_points


def car_on_road() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A road grid (ground), a car body 0.2-1.5 m above it at x 5-7 with wheel points 0-0.1 m
    up (near-ground) under it; (points, mos_ground, flagged): MOS flags the car and, as networks
    bleed, the road just ahead of it."""
    x, y = np.meshgrid(np.arange(0.0, 12.0, 0.25), np.arange(-2.0, 2.0, 0.25))
    road = np.c_[x.ravel(), y.ravel(), np.zeros(x.size)]
    road = road[~((road[:, 0] >= 5.0) & (road[:, 0] <= 7.0) & (np.abs(road[:, 1]) <= 0.9))]
    bx, bz = np.meshgrid(np.arange(5.0, 7.01, 0.2), np.arange(0.2, 1.51, 0.2))
    body = np.c_[bx.ravel(), np.full(bx.size, -0.9), bz.ravel()]
    wheels = np.array([[5.4, -0.9, 0.05], [6.6, -0.9, 0.05], [5.4, -0.9, 0.1], [6.6, -0.9, 0.1]])
    points = np.concatenate([road, body, wheels])
    mos_ground = np.r_[np.ones(len(road), bool), np.zeros(len(body), bool), np.ones(4, bool)]
    flagged = np.r_[(road[:, 0] > 7.0) & (road[:, 0] < 8.0), np.ones(len(body) + 4, bool)]
    return points, mos_ground, flagged


def test_wheels_under_a_flagged_body_are_carried_and_the_road_ahead_is_not():
    points, mos_ground, flagged = car_on_road()
    carried = carried_points(points, mos_ground, flagged, cell=0.4)
    wheels = slice(len(points) - 4, None)
    assert carried[wheels].all()
    assert not carried[: len(points) - 4].any()  # the flagged road ahead, the body itself
    assert not carried_points(points, mos_ground, flagged, cell=0.0).any()  # 0: off


def test_nothing_is_carried_without_a_flagged_body_above():
    points, mos_ground, flagged = car_on_road()
    body = ~mos_ground
    assert not carried_points(points, mos_ground, flagged & ~body, cell=0.4).any()
    # a flagged point far above (a bird, 3 m up) carries nothing
    lifted = points.copy()
    lifted[body, 2] += 3.0
    assert not carried_points(lifted, mos_ground, flagged, cell=0.4).any()


def test_the_map_removes_carried_wheels_and_keeps_the_road(tmp_path):
    points, mos_ground, flagged = car_on_road()
    log_odds = np.where(flagged, 3.0, -5.0).astype(np.float32)  # sure, but below the margin
    ground = mos_ground.copy()
    ground[-4:] = False  # the wheels: near-ground
    removed = {}
    for column in (0.4, 0.0):
        config = IntegratorConfig.model_validate(
            {"use_free_space": False, "ground": {"carried_column": column}}
        )
        integrator = VoxelMapIntegrator(config, tmp_path / str(column), mos_threshold=0.0)
        integrator.add_scan(
            0,
            points.astype(np.float32),
            np.zeros(3),
            log_odds,
            ground=ground,
            near_ground=mos_ground & ~ground,
        )
        removed[column] = next(integrator.labelled_chunks())[2]
    assert removed[0.4][-4:].all() and not removed[0.0][-4:].any()
    road = np.flatnonzero(ground)
    assert not removed[0.4][road].any()  # the flagged road ahead stays: the margin holds there
    assert removed[0.4][~mos_ground].all()


def test_late_log_odds_find_the_carried_points_too(tmp_path):
    points, mos_ground, flagged = car_on_road()
    log_odds = np.where(flagged, 3.0, -5.0).astype(np.float32)
    ground = mos_ground.copy()
    ground[-4:] = False
    config = IntegratorConfig(use_free_space=False)
    integrator = VoxelMapIntegrator(config, tmp_path, mos_threshold=0.0)
    integrator.add_scan(
        0,
        points.astype(np.float32),
        np.zeros(3),
        None,
        ground=ground,
        near_ground=mos_ground & ~ground,
    )
    integrator.set_log_odds(0, log_odds)
    moving = next(integrator.labelled_chunks())[2]
    assert moving[-4:].all() and not moving[np.flatnonzero(ground)].any()
