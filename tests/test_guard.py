"""The persistence guard: MOS evidence cannot remove what the map keeps seeing in place while
the sensor moves; free space still removes what is seen through; a standstill sensor guards
nothing."""

import numpy as np

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator

RATE = 10.0  # scans per second


def box(rng, centre, size=(0.6, 0.6, 0.6), n=300):
    return rng.uniform(
        np.subtract(centre, np.divide(size, 2)), np.add(centre, np.divide(size, 2)), (n, 3)
    )


def street(frames, ego_speed, box_at, rng_seed=0):
    """Ego along +y at ``ego_speed`` m/s (sensor 1.5 m up), a wall at x = 10 and the ground;
    ``box_at(k)`` gives the centre of the one object in scan k (None: not there).
    Yields (origin, points, object flags)."""
    rng = np.random.default_rng(rng_seed)
    for k in range(frames):
        y = k * ego_speed / RATE
        origin = np.array([0.0, y, 1.5])
        wall = np.c_[np.full(3000, 10.0), rng.uniform(y - 8, y + 8, 3000), rng.uniform(0, 4, 3000)]
        ground = np.c_[rng.uniform(1, 10, 3000), rng.uniform(y - 8, y + 8, 3000), np.zeros(3000)]
        centre = box_at(k)
        thing = np.empty((0, 3)) if centre is None else box(rng, centre)
        points = np.concatenate([wall, ground, thing]).astype(np.float32)
        flags = np.r_[np.zeros(6000, bool), np.ones(len(thing), bool)]
        yield origin, points, flags


def build(scenes, tmp_path, free_space=True, **guard):
    """Integrate with MOS calling the object (only) moving; returns the result."""
    config = IntegratorConfig(
        use_free_space=free_space,
        holdout_every=0,
        guard=IntegratorConfig().guard.model_copy(update=guard),
    )
    integrator = VoxelMapIntegrator(config, tmp_path)
    for k, (origin, points, flags) in enumerate(scenes):
        log_odds = np.where(flags, 5.0, -5.0).astype(np.float32)
        integrator.add_scan(k, points, origin, log_odds, moving_gt=flags, timestamp=k / RATE)
    if free_space:
        integrator.integrate_free_space()
    return integrator.result()


def object_kept(result):
    return (result.static & result.moving_gt).sum() / result.moving_gt.sum()


def test_a_parked_car_flagged_by_mos_is_kept_while_the_sensor_drives_past(tmp_path):
    scenes = list(street(30, 5.0, lambda k: (5.0, 7.0, 0.6)))  # 3 s, 15 m of travel
    kept = build(scenes, tmp_path / "on")
    assert object_kept(kept) >= 0.95
    assert kept.guarded[kept.moving_gt].mean() >= 0.95 and kept.mos[kept.moving_gt].all()
    off = build(scenes, tmp_path / "off", enabled=False)
    assert object_kept(off) == 0.0
    # Without the free-space pass no ray says which scans saw a cell empty: no protection.
    blind = build(scenes, tmp_path / "blind", free_space=False)
    assert object_kept(blind) == 0.0 and not blind.guarded.any()


def test_a_standstill_sensor_guards_nothing_not_even_a_person_who_stands(tmp_path):
    standing = build(street(30, 0.0, lambda k: (5.0, 0.0, 0.9)), tmp_path / "a")
    assert object_kept(standing) == 0.0 and not standing.guarded.any()


def test_a_person_walking_past_a_parked_sensor_is_removed(tmp_path):
    walking = build(street(40, 0.0, lambda k: (5.0, -2.0 + 0.1 * k, 0.9)), tmp_path, True)
    assert object_kept(walking) == 0.0


def test_a_slow_pedestrian_is_not_guarded_while_the_sensor_drives(tmp_path):
    # 0.8 m/s: a cell holds part of the 0.6 m body for about a second, from several viewpoints;
    # the rays to the wall behind see its cells free before and after it passes.
    scenes = list(street(40, 5.0, lambda k: (5.0, 3.0 + 0.08 * k, 0.9)))
    walking = build(scenes, tmp_path / "a", True)
    assert object_kept(walking) == 0.0 and not walking.guarded[walking.moving_gt].any()
    # The scans that saw its cells empty are what decide: ignore them and it would be guarded.
    blind = build(scenes, tmp_path / "b", True, min_hit_ratio=0.01)
    assert blind.guarded[blind.moving_gt].mean() > 0.2


def test_a_car_waiting_at_a_light_is_kept_and_removed_once_seen_through(tmp_path):
    # Waits 2 s, then is gone: the later scans see the wall through its place.
    scenes = list(street(30, 5.0, lambda k: (5.0, 8.0, 0.9) if k < 20 else None))
    result = build(scenes, tmp_path / "a", True, min_hit_ratio=0.5)  # the guard protects it ...
    assert result.guarded[result.moving_gt].mean() >= 0.9
    seen_through = result.void & result.moving_gt
    assert seen_through.sum() >= 0.5 * result.moving_gt.sum()
    assert result.moving[seen_through].all()  # ... free space removes it all the same


def test_seen_free_scans_count_against_persistence(tmp_path):
    # A car that waits 1 s and leaves: 10 hits, then 20 scans that see its cells free.
    scenes = list(street(30, 5.0, lambda k: (5.0, 3.0, 0.9) if k < 10 else None))
    result = build(scenes, tmp_path, True)
    inside = result.moving_gt & ~result.void  # not removed by free space: left to the guard
    assert result.guarded[result.moving_gt].mean() < 0.5
    assert not result.static[inside & ~result.guarded].any()  # MOS removes all it may


def test_the_guard_needs_travel_and_time(tmp_path):
    parked = list(street(30, 5.0, lambda k: (5.0, 7.0, 0.6)))
    assert object_kept(build(parked, tmp_path / "a", min_travel=20.0)) == 0.0
    assert object_kept(build(parked, tmp_path / "b", min_span=4.0)) == 0.0
    assert object_kept(build(parked, tmp_path / "c", min_hit_scans=31)) == 0.0
    # passed from the side, its direction turns by about 110 degrees
    assert object_kept(build(parked, tmp_path / "d", min_viewpoint_change=150.0)) == 0.0


def test_the_guard_decided_for_mos_flagged_voxels_gives_the_full_decisions_map(tmp_path):
    from test_free_space_tiles import _driven

    from staticmap.integrator.result import map_counts

    integrator = _driven(tmp_path, budget=10**9)
    restricted = integrator.result()  # the build's: the guard asked about MOS-flagged voxels
    asked = integrator.flags.mos.to_array()
    assert 0 < asked.sum() < len(integrator.index) and not integrator.flags.guard_everywhere
    everywhere = integrator.guarded  # every voxel decided
    assert integrator.flags.guard_everywhere and everywhere[~asked].any()
    full = integrator.result()
    assert restricted.guarded.sum() < full.guarded.sum()
    np.testing.assert_array_equal(restricted.moving, full.moving)
    np.testing.assert_array_equal(restricted.guarded & restricted.mos, full.guarded & full.mos)
    assert map_counts(restricted) == map_counts(full)
    assert map_counts(full)["guard_kept_against_mos"] > 0
