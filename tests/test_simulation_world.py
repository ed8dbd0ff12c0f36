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
