"""Returns real surfaces give: porous vegetation, glass, thin structures, mixed pixels, self returns.

Every check compares scans of one town with a knob off and on, or two scans taken from the
same pose (the ego waits at the start: ``standstill``).
"""

import numpy as np
from scipy.spatial import cKDTree

from mambamos.labels import semantic
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.returns import mix_edges

VEGETATION = 70


def waiting_config(**sections) -> SimulationConfig:
    """32 beams, ego standing still for 5 s so frames 0-3 share one pose."""
    values = {
        "frames": 4,
        "seed": 2,
        "standstill": 5.0,
        "sensor": {"beams": 32, "columns": 1024, "max_range": 40.0},
        "world": {},
    }
    values.update(sections)
    return SimulationConfig.model_validate(values)


def world_points(scan, semantic_id):
    return scan.world_points()[semantic(scan.labels) == semantic_id]


def small_town(**sections) -> SimulationConfig:
    """The waiting config in a small town with a short range: the ground mesh builds in ~1 s."""
    config = waiting_config(**sections).model_dump()
    config["sensor"]["max_range"] = 30.0
    config["world"].update(
        {"block_width": 64.0, "block_height": 44.0, "corner_radius": 12.0},
        **sections.get("world", {}),
    )
    return SimulationConfig.model_validate(config)


def test_porous_vegetation_is_a_fresh_draw_every_scan():
    solid = simulate(small_town())
    porous = simulate(small_town(returns={"vegetation_porosity": 0.7, "vegetation_interior": 1.0}))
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
    solid = simulate(small_town())[0]
    through = simulate(
        small_town(returns={"vegetation_porosity": 0.5, "vegetation_interior": 0.0})
    )[0]
    kept = (semantic(through.labels) == VEGETATION).sum() / (
        semantic(solid.labels) == VEGETATION
    ).sum()
    assert 0.4 < kept < 0.6


def test_glass_passes_a_share_of_rays():
    world = {"world": {"glass_facades": 1.0}}
    opaque = simulate(small_town(**world))[0]
    lost = simulate(small_town(**world, returns={"glass_pass": 0.5, "glass_behind": 0.0}))[0]
    behind = simulate(small_town(**world, returns={"glass_pass": 0.5, "glass_behind": 1.0}))[0]
    building = [(semantic(scan.labels) == 50).sum() for scan in (opaque, lost, behind)]
    # Half the rays on glass give no return (the solid pilasters still do) ...
    assert 0.4 * building[0] < building[1] < 0.75 * building[0]
    # ... or return from the building's far wall behind the glass, farther away.
    assert building[2] > 0.9 * building[0]
    far = [
        np.median(np.linalg.norm(s.points[semantic(s.labels) == 50], axis=1))
        for s in (opaque, behind)
    ]
    assert far[1] > far[0] + 1.0


def test_wires_and_thin_poles_return_intermittently():
    world = {"world": {"wires": 30, "thin_poles": 60}}
    every = simulate(small_town(**world))
    few = simulate(small_town(**world, returns={"thin_return": 0.2}))
    wires_every = np.array([(semantic(every[i].labels) == 52).sum() for i in range(3)])
    wires_few = np.array([(semantic(few[i].labels) == 52).sum() for i in range(3)])
    assert wires_every.min() > 10
    assert wires_few.sum() < 0.4 * wires_every.sum()
    # From one pose, the wire points that come back differ from scan to scan.
    a, b = (world_points(few[i], 52) for i in (0, 1))
    assert cKDTree(a).query(b)[0].max() > 0.1


def test_mix_edges_blends_across_depth_edges():
    rng = np.random.default_rng(0)
    grid = np.full((200, 8), 20.0)
    grid[100:, :] = 5.0  # a foreground object covers half the columns
    grid[:, 0] = np.inf  # a top beam with no returns
    mixed = mix_edges(grid.ravel(), 200, 0.5, 1.0, rng).reshape(200, 8)
    changed = mixed != grid
    assert not changed[:, 0].any()  # misses stay misses
    rows = np.flatnonzero(changed.any(axis=1))
    assert set(rows) <= {0, 99, 100, 199}  # only the columns at the two edges (azimuth wraps)
    beams = mix_edges(grid.T.ravel(), 8, 1.0, 1.0, rng)  # an edge between beams is not mixed
    assert np.array_equal(beams, grid.T.ravel())
    assert 0.2 < changed[[0, 99, 100, 199], 1:].mean() < 0.8
    assert ((mixed[changed] > 5.0) & (mixed[changed] < 20.0)).all()  # between fore- and background


def test_mixed_pixels_put_a_few_points_between_surfaces():
    clean = simulate(small_town())[0]
    mixed = simulate(small_town(returns={"mixed_pixels": 0.5}))[0]
    off_surface = cKDTree(clean.points).query(mixed.points)[0] > 0.3
    assert 0.002 < off_surface.mean() < 0.1


def test_self_returns_come_from_the_ego_body_in_some_scans():
    sensor = {"sensor": {"beams": 32, "columns": 1024, "max_range": 30.0, "min_range": 0.5}}
    always = simulate(
        small_town(**sensor, returns={"self_return_scans": 1.0, "self_return_share": 0.05})
    )
    scan = always[0]
    own = semantic(scan.labels) == 9
    ranges = np.linalg.norm(scan.points[own], axis=1)
    assert 20 < own.sum() < 1000 and ranges.min() >= 1.0 and ranges.max() <= 3.1
    assert (np.abs(scan.points[own, 1]) < 1.0).all()  # on the car: hood and trunk
    sometimes = simulate(small_town(**sensor, frames=8, returns={"self_return_scans": 0.5}))
    with_returns = [(semantic(sometimes[i].labels) == 9).any() for i in range(8)]
    assert any(with_returns) and not all(with_returns)
    # The body blocks the steep rays in front of and behind the car in every scan.
    near = lambda s: (np.linalg.norm(s.points[:, :2], axis=1) < 3.0).sum()  # noqa: E731
    assert near(sometimes[int(np.argmin(with_returns))]) < near(simulate(small_town(**sensor))[0])
