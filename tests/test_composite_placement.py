"""Composition's placement (composite_draw, composite_place): what is drawn is what gets placed.

Each object is drawn first (kind, mesh, speed, stops, crossing) and only its placement is retried,
so that fast cars and buses are placed as often as slow persons; footprints are rows of circles
(a long bus fits a lane), the ego's own returns take no cell, and every path stays clear of the
ego and of real structure (a synthetic wall here; the KITTI-360 drive in the slow test).
"""

from __future__ import annotations

import numpy as np
import pytest
from composite_scene import HEIGHT, WALL_Y, StaticBackground

from staticmap.simulation.composite import CompositeConfig, CompositedSequence
from staticmap.simulation.composite_ground import BackgroundGrid
from staticmap.simulation.composite_objects import KINDS, object_parts
from staticmap.simulation.composite_place import circles, footprint


def test_a_footprint_covers_the_object_and_hugs_its_sides():
    rng = np.random.default_rng(0)
    for kind in KINDS:
        parts = object_parts(kind, rng)
        shape = footprint(parts)
        vertices = np.concatenate([v[:, :2] for v, _ in parts])
        world = circles(np.zeros((1, 2)), np.zeros(1), shape)[0]
        nearest = np.linalg.norm(vertices[:, None] - world[None], axis=-1).min(axis=1)
        assert np.all(nearest <= shape.radius + 1e-9), kind
    bus = footprint(object_parts("bus", rng))
    assert bus.radius < 1.6  # a 2.5 m wide bus, not a 13 m circle


def test_the_ego_s_own_returns_take_no_cell():
    xy = np.random.default_rng(1).uniform(-10, 10, (4000, 2))
    ground = np.c_[xy, np.zeros(len(xy))]
    mount = np.c_[np.full((30, 2), [1.9, 0.0]), np.full(30, 1.8)]  # 1.8 m up, 1.9 m from the sensor
    points = np.concatenate([ground, mount])
    taken = BackgroundGrid(points)
    free = BackgroundGrid(points, structure=np.r_[np.ones(len(ground), bool), np.zeros(30, bool)])
    assert taken.clearance([[1.9, 0.0]])[0] == 0.0
    assert free.clearance([[1.9, 0.0]])[0] > 5.0
    assert free.seen([[1.9, 0.0], [50.0, 50.0]]).tolist() == [True, False]


def _fast_cars(seed: int) -> CompositedSequence:
    config = CompositeConfig(seed=seed, movers=8, standing=3, kinds=["car", "bus"], crossing=0.0)
    return CompositedSequence(StaticBackground(10), config=config)


def test_every_drawn_car_and_bus_is_placed_and_keeps_clear_of_the_ego_and_the_wall():
    sequence = _fast_cars(4)
    moving = [d for d in sequence.draws if not d["standing"]]
    assert len(moving) == 8 and all(d["placed"] for d in moving)  # nothing was drawn again
    assert max(d["cruise"] for d in moving) > 4.0  # fast ones among them
    assert sum(m.distance[-1] > 0 for m in sequence.movers) == 8
    for mover in sequence.movers:
        shape = footprint(mover.parts)
        xy, yaw = mover.poses(sequence.timestamps)
        world = circles(xy, yaw, shape)
        assert np.all(np.linalg.norm(world, axis=-1) >= shape.radius + 2.0)  # the ego at the origin
        assert np.all(world[..., 1] + shape.radius <= WALL_Y)  # never through the wall
    scan = sequence[5]
    inserted = scan.labels >> 16 >= 1000
    assert inserted.any() and np.all(scan.points[inserted, 2] > -HEIGHT - 0.1)


def test_placement_is_the_same_for_the_same_seed():
    a, b = _fast_cars(7), _fast_cars(7)
    assert a.draws == b.draws
    for first, second in zip(a.movers, b.movers):
        np.testing.assert_array_equal(first.poses(a.timestamps)[0], second.poses(b.timestamps)[0])


def test_a_drawn_kind_that_fits_nowhere_is_told(caplog):
    # Objects must keep 100 m from the ego: no bus fits anywhere, and the warning says so.
    config = CompositeConfig(
        seed=1, movers=1, standing=0, kinds=["bus"], ego_clearance=100.0, place_tries=5
    )
    sequence = CompositedSequence(StaticBackground(10), config=config)
    assert sequence.movers == [] and len(sequence.draws) == 3  # drawn again twice
    assert all(not d["placed"] and d["tries"] == 5 for d in sequence.draws)
    assert "3 of 3 drawn moving objects fitted nowhere" in caplog.text
    assert "bus" in caplog.text and "placed 0 of 1 moving" in caplog.text


@pytest.mark.slow
def test_fast_cars_are_placed_on_the_kitti360_drive():
    """On the real narrow street (parked cars both sides) the drawn cars, vans and buses are placed
    as drawn: none fitted nowhere, and fast ones (4 m/s and more) among them."""
    from real_data import require_kitti360

    from staticmap.datasets import open_sequence
    from staticmap.poses.pipeline import PosesConfig, estimate_poses

    background = open_sequence(require_kitti360().parent)
    poses = estimate_poses(background, PosesConfig(detect_loops=False)).odometry.poses
    config = CompositeConfig(
        seed=902, movers=12, standing=4, kinds=["car", "van", "bus"], ignore_beyond=50
    )
    sequence = CompositedSequence(background, poses, config)
    moving = [d for d in sequence.draws if not d["standing"]]
    placed = [d for d in moving if d["placed"]]
    assert len(placed) == 12
    assert len(placed) >= 0.8 * len(moving), (
        f"{len(moving) - len(placed)} of {len(moving)} fitted nowhere"
    )
    assert sum(d["cruise"] >= 4.0 for d in placed) >= 3
