"""Static structure beyond clean primitives: hedges along the verge and irregular clutter."""

import numpy as np

from mambamos.labels import is_moving, semantic
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation import road as cross


def town(**world) -> SimulationConfig:
    return SimulationConfig.model_validate(
        {
            "frames": 2,
            "seed": 8,
            "standstill": 5.0,
            "sensor": {"beams": 32, "columns": 1024, "max_range": 30.0},
            "world": {"block_width": 64.0, "block_height": 44.0, "corner_radius": 12.0, **world},
        }
    )


def test_hedges_line_the_verge():
    sequence = simulate(town(hedges=0.7))
    plain, hedged = simulate(town())[0], sequence[0]
    vegetation = [semantic(s.labels) == 70 for s in (plain, hedged)]
    assert vegetation[1].sum() > 1.5 * vegetation[0].sum()
    points = hedged.world_points()[vegetation[1]].astype(np.float64)
    offset = np.abs(sequence.loop.lateral_offset(points[:, :2]))
    assert np.median(offset) > cross.SIDEWALK_EDGE  # on the verge, between sidewalk and buildings


def test_clutter_stands_on_sidewalks_and_verges_and_is_static():
    sequence = simulate(town(clutter=80))
    scan = sequence[0]
    sem = semantic(scan.labels)
    assert {99, 52} <= set(np.unique(sem).tolist())
    assert not is_moving(scan.labels).any()
    clutter = np.isin(sem, [99, 52])
    offset = np.abs(
        sequence.loop.lateral_offset(scan.world_points()[clutter][:, :2].astype(np.float64))
    )
    assert (offset > cross.CURB).all()  # never on the road


def test_lane_barriers_stand_beside_the_ego_lane_clear_of_it():
    # Issue 26: static walls 1.5-2 m from the sensor, which 2 Hz keyframes see as motion.
    sequence = simulate(town(lane_barriers=30))
    scan = sequence[0]
    sem = semantic(scan.labels)
    offset = sequence.loop.lateral_offset(scan.world_points().astype(np.float64)[:, :2])
    in_road = np.abs(offset) < cross.ROAD_EDGE
    barrier = in_road & np.isin(sem, [51, 52, 70])
    assert barrier.sum() > 500
    assert not is_moving(scan.labels[barrier]).any()
    gap = np.abs(offset[barrier] - cross.EGO_LANE)
    assert gap.min() > 1.2  # the ego car (1.8 m wide) passes
    assert np.median(gap) < 2.0  # right beside it
    plain = simulate(town())[0]
    plain_offset = sequence.loop.lateral_offset(plain.world_points().astype(np.float64)[:, :2])
    plain_sem = semantic(plain.labels)
    assert not (np.isin(plain_sem, [51, 52, 70]) & (np.abs(plain_offset) < cross.ROAD_EDGE)).any()
