"""Towns of several blocks: routes through a street grid that revisit streets either way,
wider streets and sparser or denser buildings; the default town stays the old loop."""

from __future__ import annotations

import numpy as np
import pytest

from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.road import RoadLoop
from staticmap.simulation.routes import RoadRoute, route_nodes
from staticmap.simulation.towns import TownConfig, make_road


def _heading_steps_deg(road: RoadLoop) -> np.ndarray:
    heading = np.unwrap(np.arctan2(road.tangents[:, 1], road.tangents[:, 0]))
    return np.degrees(np.abs(np.diff(heading)))


@pytest.mark.parametrize(
    "town",
    [
        TownConfig(route="three_blocks"),
        TownConfig(route="grid_tour"),
        TownConfig(route="perimeter", blocks_x=2, blocks_y=1),
    ],
)
def test_routes_are_closed_smooth_and_centred(town):
    road = make_road(town, 60.0, 45.0, 12.0)
    steps = np.linalg.norm(np.diff(road.points, axis=0, append=road.points[:1]), axis=1)
    assert steps.max() < 0.06  # closed: the last point leads back to the first
    assert _heading_steps_deg(road).max() < 0.5  # turns are arcs, no kinks
    assert np.allclose(
        np.abs(road.points).max(axis=0), [30.0 * town.blocks_x, 22.5 * town.blocks_y], atol=0.1
    )
    assert road.is_straight(0.0) and 0.5 < road.straight.mean() < 0.95


def _passes(road: RoadLoop, xy: np.ndarray) -> np.ndarray:
    """Tangents of every pass of the route within 0.1 m of ``xy``, one per pass."""
    near = np.flatnonzero(np.linalg.norm(road.points - xy, axis=1) < 0.1)
    breaks = np.flatnonzero(np.diff(road.arc[near]) > 1.0)
    return road.tangents[near[np.r_[0, breaks + 1]]]


def test_routes_drive_some_streets_twice_in_opposite_directions():
    tour = make_road(TownConfig(route="grid_tour"), 60.0, 45.0, 12.0)
    # Mid-street points of the four two-way streets: each passed twice, in opposite directions.
    for xy in ([30.0, -45.0], [60.0, -22.5], [-60.0, 22.5], [-30.0, 45.0]):
        tangents = _passes(tour, np.asarray(xy))
        assert len(tangents) == 2 and np.dot(tangents[0], tangents[1]) < -0.99, xy
    for xy in ([-30.0, -45.0], [0.0, 22.5], [0.0, -22.5]):  # the other streets: once
        assert len(_passes(tour, np.asarray(xy))) == 1, xy
    blocks = make_road(TownConfig(route="three_blocks"), 60.0, 45.0, 12.0)
    twice = _passes(blocks, np.array([0.0, -22.5]))  # the middle block's bottom street
    assert len(twice) == 2 and np.dot(twice[0], twice[1]) < -0.99
    assert len(_passes(blocks, np.array([-60.0, 22.5]))) == 1


def test_bad_routes_are_refused():
    with pytest.raises(ValueError, match="turns back"):
        RoadRoute([(0, 0), (1, 0), (0, 0), (0, 1)], 60.0, 45.0, 12.0)
    with pytest.raises(ValueError, match="shorter than its two turns"):
        RoadRoute([(0, 0), (1, 0), (1, 1), (0, 1)], 20.0, 45.0, 12.0)
    with pytest.raises(ValueError, match="3 x 1"):
        TownConfig(route="three_blocks", blocks_x=2)
    with pytest.raises(ValueError, match="unknown route"):
        route_nodes("spiral", 1, 1)
    assert TownConfig(route="grid_tour").blocks_x == 2


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_a_route_town_is_simulated_with_streets_facades_and_the_ego_on_the_road():
    config = SimulationConfig(
        frames=3,
        seed=2,
        sensor={"beams": 32, "columns": 256},
        world={"block_width": 60.0, "block_height": 45.0},
        town={"route": "three_blocks", "facade_setback": 4.0},
    )
    sequence = simulate(config)
    assert isinstance(sequence.loop, RoadRoute)
    offsets = sequence.loop.lateral_offset(sequence.poses[:, :2, 3])
    assert np.allclose(offsets, -1.6, atol=0.05)  # the ego lane, right of the centre line
    scan = sequence[2]
    assert {40, 50} <= set(np.unique(scan.labels).tolist())  # road and buildings
    world = scan.points @ scan.pose[:3, :3].T + scan.pose[:3, 3]
    facades = world[scan.labels == 50]
    assert np.abs(sequence.loop.lateral_offset(facades[:, :2])).min() > 14.5 + 4.0 - 1.0
    # No car in the lane a return pass drives: the ego would drive through it.
    assert all(abs(a.offset - 1.6) > 1.0 for a in sequence.agents if a.lateral is None)


def test_building_gap_scales_the_density_of_the_rows():
    from staticmap.simulation import scene, shapes
    from staticmap.simulation.terrain import Terrain

    road = RoadLoop(200.0, 120.0, 16.0)  # long rows: the count follows the gaps, not the draw
    terrain = Terrain(road, np.random.default_rng(0))

    def buildings(gap: float) -> int:
        return len(
            scene.add_buildings(
                shapes.MeshBuilder(), road, terrain, np.random.default_rng(0), gap_scale=gap
            )
        )

    assert buildings(3.0) < buildings(1.0) < buildings(0.3)
