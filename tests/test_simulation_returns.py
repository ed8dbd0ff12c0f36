"""Returns real surfaces give: porous vegetation, glass, thin structures, mixed pixels, self returns.

Every check compares scans of one town with a knob off and on, or two scans taken from the
same pose (the ego waits at the start: ``standstill``).
"""

import numpy as np
import pytest
from scipy.spatial import cKDTree

from staticmap.labels import semantic
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.returns import mix_edges

VEGETATION = 70


def waiting_config(**sections) -> SimulationConfig:
    """32 beams, ego standing still for 5 s so frames 0-3 share one pose."""
    values = {"frames": 4, "seed": 2, "standstill": 5.0,
              "sensor": {"beams": 32, "columns": 1024, "max_range": 40.0}}
    values.update(sections)
    return SimulationConfig.model_validate(values)


def world_points(scan, semantic_id):
    return scan.world_points()[semantic(scan.labels) == semantic_id]


def test_porous_vegetation_is_a_fresh_draw_every_scan():
    solid = simulate(waiting_config())
    porous = simulate(waiting_config(returns={"vegetation_porosity": 0.7, "vegetation_interior": 1.0}))
    assert np.allclose(solid.poses[0], solid.poses[1])

    def spread(sequence):  # mean distance from the tree points of scan 1 to those of scan 0
        a, b = world_points(sequence[0], VEGETATION), world_points(sequence[1], VEGETATION)
        return cKDTree(a).query(b)[0].mean()

    # A solid hull gives the same surface twice; leaves hit at random depths do not.
    assert spread(porous) > 2.0 * spread(solid)
    # Rays that return from inside the crown come back from farther than its hull.
    hull = np.linalg.norm(world_points(solid[0], VEGETATION) - solid.poses[0][:3, 3], axis=1)
    inside = np.linalg.norm(world_points(porous[0], VEGETATION) - porous.poses[0][:3, 3], axis=1)
    assert np.median(inside) > np.median(hull) + 0.2


def test_vegetation_rays_pass_through():
    solid = simulate(waiting_config())[0]
    through = simulate(waiting_config(returns={"vegetation_porosity": 0.5, "vegetation_interior": 0.0}))[0]
    kept = (semantic(through.labels) == VEGETATION).sum() / (semantic(solid.labels) == VEGETATION).sum()
    assert 0.4 < kept < 0.6
