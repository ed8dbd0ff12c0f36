"""Anything can move, anything can stand: generic movers, static movables in the lanes,
crossings, cars pulling out, stopped agents labelled static; nothing moves through the ego."""

import numpy as np
import pytest

from mambamos.labels import is_moving, semantic
from staticmap.simulation import SimulationConfig, randomized_config, simulate
from staticmap.simulation import road as cross
from staticmap.simulation.agents_extra import _clear_of_ego

NO_TRAFFIC = {"moving_cars": 0, "pedestrians": 0, "cyclists": 0}
SMALL_TOWN = {
    "block_width": 64.0,
    "block_height": 44.0,
    "corner_radius": 12.0,
    "parked_cars": 0,
    "standing_people": 0,
}


def config(frames=20, standstill=5.0, traffic=None, world=None, max_range=30.0) -> SimulationConfig:
    return SimulationConfig.model_validate(
        {
            "frames": frames,
            "seed": 5,
            "standstill": standstill,
            "sensor": {"beams": 32, "columns": 1024, "max_range": max_range},
            "world": {**SMALL_TOWN, **(world or {})},
            "traffic": {**NO_TRAFFIC, **(traffic or {})},
        }
    )


def instance_centroids(scan, semantic_ids, min_points=20):
    sem, instance = semantic(scan.labels), scan.labels >> 16
    world = scan.world_points()
    return {
        int(i): world[(instance == i) & np.isin(sem, semantic_ids)].mean(0)
        for i in np.unique(instance[np.isin(sem, semantic_ids)])
        if ((instance == i) & np.isin(sem, semantic_ids)).sum() >= min_points
    }


def test_generic_movers_have_moving_labels_and_move():
    # Movers start 40 m or more away along the road: a longer range sees them.
    sequence = simulate(config(traffic={"generic_movers": 20, "stop_and_go": 0.0}, max_range=60.0))
    movers = [a for a in sequence.agents if a.semantic == 259]
    assert len(movers) == 20
    moved = [
        np.hypot(
            *(
                sequence.loop.frame(a.arc_length(2.0), a.offset)[0]
                - sequence.loop.frame(a.arc_length(0.0), a.offset)[0]
            )
        )
        for a in movers
    ]
    assert min(moved) > 0.5
    first, last = sequence[5], sequence[19]
    for scan in (first, last):
        assert (is_moving(scan.labels) == (semantic(scan.labels) == 259)).all()
    assert (semantic(last.labels) == 259).sum() > 50
    a, b = instance_centroids(first, [259], 10), instance_centroids(last, [259], 10)
    shifts = [np.linalg.norm(a[i] - b[i]) for i in set(a) & set(b)]
    assert shifts and max(shifts) > 0.5  # seen from the waiting ego, the shapes move


def test_static_movables_stand_in_the_lanes_and_stay_static():
    sequence = simulate(
        config(world={"static_generic": 25, "lane_parked_cars": 8, "road_people": 8})
    )
    first, last = sequence[0], sequence[3]
    sem = semantic(first.labels)
    movable = np.isin(sem, [10, 20, 30])
    assert {10, 20, 30} <= set(np.unique(sem).tolist()) and not is_moving(first.labels).any()
    offset = sequence.loop.lateral_offset(first.world_points()[movable][:, :2].astype(np.float64))
    assert (np.abs(offset) < cross.ROAD_EDGE).sum() > 50  # some stand in the road ...
    assert (np.abs(offset - cross.EGO_LANE) > 0.95).all()  # ... but none in the ego's lane
    a, b = instance_centroids(first, [10, 20, 30]), instance_centroids(last, [10, 20, 30])
    assert len(set(a) & set(b)) >= 5
    assert max(np.linalg.norm(a[i] - b[i]) for i in set(a) & set(b)) < 0.1


def test_crossing_pedestrians_cross_the_road_clear_of_the_ego():
    sequence = simulate(config(frames=150, standstill=0.5, traffic={"crossing_pedestrians": 10}))
    crossers = [a for a in sequence.agents if a.lateral is not None and a.semantic == 254]
    assert len(crossers) >= 8
    # Each starts on a sidewalk and walks into the road; most cross the ego's lane in 16 s.
    assert all(abs(a.lateral[0]) > cross.CURB and np.ptp(a.lateral) > 5.0 for a in crossers)
    assert sum(a.lateral.min() < cross.EGO_LANE < a.lateral.max() for a in crossers) >= 5
    assert_clear_of_the_ego(sequence, crossers)


def assert_clear_of_the_ego(sequence, agents, duration=15.0):
    """No agent's centre comes within the ego car's box (plus a margin) at any time."""
    times = np.arange(0, duration, 0.05)
    poses = np.stack([sequence.ego.pose(t) for t in times])
    for agent in agents:
        arc = np.array([agent.arc_length(t) for t in times])
        offset = np.array([agent.offset_at(t) for t in times])
        xy, _ = sequence.loop.frame(arc, offset)
        local = np.einsum("nij,ni->nj", poses[:, :2, :2], xy - poses[:, :2, 3])
        inside = (np.abs(local[:, 0]) < 3.0) & (np.abs(local[:, 1]) < 1.3)
        assert not inside.any(), (
            f"agent {agent.instance} ({agent.semantic}) in the ego at {times[inside][0]:.2f} s"
        )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_nothing_moves_through_the_ego_in_randomized_drives(seed):
    sequence = simulate(randomized_config(seed, frames=150))
    assert_clear_of_the_ego(sequence, sequence.agents, duration=150 / sequence.config.rate_hz)


def test_a_crossing_in_the_egos_way_is_refused():
    sequence = simulate(config(frames=100, standstill=0.5))
    steps = 600
    lateral = np.full(steps, cross.EGO_LANE)  # standing in the ego lane for 12 s
    ahead = float(sequence.ego.arc[int(5.0 / 0.01)])  # where the ego is after 5 s
    assert not _clear_of_ego(sequence.ego, sequence.loop.length, ahead, lateral)
    assert _clear_of_ego(sequence.ego, sequence.loop.length, ahead, np.full(steps, 8.0))


def test_cars_pull_out_from_the_curb_and_are_static_while_parked():
    sequence = simulate(config(frames=100, traffic={"pulling_out": 6, "stopped_static": True}))
    cars = [a for a in sequence.agents if a.lateral is not None and a.semantic == 252]
    assert len(cars) == 6
    for car in cars:
        assert abs(car.offset_at(0.0)) == pytest.approx(cross.PARKING, abs=1e-6)
        assert car.semantic_at(0.0, True) == 10 and car.semantic_at(0.0, False) == 252
        end = len(car.distance) * 0.02 - 0.05
        if car.speed(end) > 1.0:  # it has left: now in its lane, and moving
            assert car.offset_at(end) == pytest.approx(car.offset, abs=1e-6)
            assert car.semantic_at(end, True) == 252


def test_stopped_agents_are_labelled_static():
    moving = {"moving_cars": 6, "pedestrians": 8, "stop_and_go": 1.0}
    labelled = simulate(
        config(
            frames=60, standstill=10.0, traffic={**moving, "stopped_static": True}, max_range=60.0
        )
    )
    times = np.arange(0, 6.0, 0.1)
    stops = [(a, t) for a in labelled.agents for t in times if a.speed(t) < 0.1]
    assert stops and all(a.semantic_at(t, True) in (10, 30) for a, t in stops)
    goes = [(a, t) for a in labelled.agents for t in times if a.speed(t) > 0.5]
    assert goes and all(a.semantic_at(t, True) in (252, 254) for a, t in goes)
    # In the scans: some instance is moving in one frame and static in another.
    seen: dict[int, set] = {}
    for index in range(0, 60, 6):
        scan = labelled[index]
        for instance, sem in zip(scan.labels >> 16, semantic(scan.labels)):
            if instance:
                seen.setdefault(int(instance), set()).add(int(sem))
    assert any({10, 252} <= s or {30, 254} <= s for s in seen.values())
