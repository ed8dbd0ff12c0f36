"""The free-space pass over groups of tiles gives the one-pass void, held-out void and guard."""

import numpy as np
import pytest
from test_free_space_casting import _Helper
from test_free_space_casting import _integrated as integrated_wall

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator, tiles
from staticmap.integrator.tiles import FreeSpacePlan


def _integrated(tmp_path, budget, helper=None):
    # d_p 2 as in a build with estimated poses; a range that leaves some groups out of reach
    config = IntegratorConfig(
        holdout_every=3, pose_error=2, free_space_range=9.0, free_space_tile_voxels=budget
    )
    return integrated_wall(tmp_path, helper, config)


@pytest.mark.parametrize("two_casters", [False, True])
def test_many_groups_give_the_one_pass_result(tmp_path, monkeypatch, two_casters):
    alone = _integrated(tmp_path / "one", budget=10**9)
    monkeypatch.setattr(tiles, "TILE_CELL_BITS", 2)  # 1.2 m tiles: many on a small scene
    integrator = VoxelMapIntegrator(
        alone.config.model_copy(update={"free_space_tile_voxels": 2000}), tmp_path / "plan"
    )
    origins = np.array([alone.store.origins[k] for k in alone.scans])
    plan = FreeSpacePlan(integrator.config, alone.index, alone.guard, origins, tmp_path, 2)
    assert plan.count > 5  # the budget cuts the map into many groups
    assert min(len(s) for s in plan.scans) < len(origins)  # some scans do not reach some groups
    helper = _Helper() if two_casters else None
    tiled = _integrated(tmp_path / "tiled", budget=2000, helper=helper)
    if two_casters:
        assert 0 < helper.cast_scans
    assert alone.void.any() and alone.held_out_void.any() and alone.guard.free_scans.any()
    np.testing.assert_array_equal(alone.void, tiled.void)
    np.testing.assert_array_equal(alone.held_out_void, tiled.held_out_void)
    np.testing.assert_array_equal(alone.guard.free_scans, tiled.guard.free_scans)
    np.testing.assert_array_equal(alone.guarded, tiled.guarded)
    assert not list((tmp_path / "tiled").glob("free_space_group*"))  # the tallies were added up


def _shrink_memory(monkeypatch):
    """Tiny areas, pages and budgets: the index and the per-id state go to disk and come
    back all through the build."""
    from staticmap.integrator import areas, guard, pages

    monkeypatch.setattr(areas, "AREA_BITS", 3)  # 0.8 m areas
    monkeypatch.setattr(guard, "CELL_AREA_BITS", 2)  # 1.2 m areas of guard cells
    monkeypatch.setattr(areas, "IDLE_TICKS", 1)
    monkeypatch.setattr(areas, "RESIDENT_AREAS", 8)
    monkeypatch.setattr(pages, "PAGE_BITS", 8)
    monkeypatch.setattr(pages, "IDLE_TICKS", 1)
    monkeypatch.setattr(pages, "RESIDENT_PAGES", 4)


def _drive(frames=12):
    """The sensor drives 2 m a frame along a wall (x = 10) over ground, seeing 4 m either side
    of it, with a box moving beside it: the first frames' voxels fall behind, and the last
    three frames come back to the start (a revisit)."""
    rng = np.random.default_rng(1)
    for k in range(frames):
        y = 2.0 * (k if k < frames - 3 else k - frames + 3)
        wall = np.c_[np.full(2000, 10.0), rng.uniform(y - 4, y + 4, 2000), rng.uniform(0, 4, 2000)]
        ground = np.c_[rng.uniform(1, 10, 2000), rng.uniform(y - 4, y + 4, 2000), np.zeros(2000)]
        box = np.c_[
            rng.uniform(4.7, 5.3, 300),
            rng.uniform(-0.3, 0.3, 300) + y + 0.5 * k,
            rng.uniform(0.3, 0.9, 300),
        ]
        moving = np.r_[np.zeros(4000, bool), np.ones(300, bool)]
        # MOS flags the box and a strip of the wall (which the guard may keep)
        log_odds = np.where(moving | (np.r_[wall[:, 2], ground[:, 2], box[:, 2]] > 3.5), 5.0, -5.0)
        yield (
            np.array([0.0, y, 1.5]),
            np.concatenate([wall, ground, box]).astype(np.float32),
            moving,
            log_odds.astype(np.float32),
        )


def _driven(folder, budget, helper=None):
    config = IntegratorConfig(
        holdout_every=3, pose_error=2, free_space_range=9.0, free_space_tile_voxels=budget
    )
    integrator = VoxelMapIntegrator(config, folder)
    for k, (origin, points, moving, log_odds) in enumerate(_drive()):
        integrator.add_scan(k, points, origin, log_odds, moving_gt=moving, timestamp=0.1 * k)
    integrator.integrate_free_space(helper=helper)
    return integrator


# two casters by default (the labeler process's share); one alone with -m slow (7 s each)
@pytest.mark.parametrize("two_casters", [pytest.param(False, marks=pytest.mark.slow), True])
def test_spilled_areas_and_pages_give_the_in_memory_map(tmp_path, monkeypatch, two_casters):
    alone = _driven(tmp_path / "one", budget=10**9)
    _shrink_memory(monkeypatch)
    monkeypatch.setattr(tiles, "TILE_CELL_BITS", 2)
    helper = _Helper() if two_casters else None
    spilled = _driven(tmp_path / "spilled", budget=2000, helper=helper)
    assert spilled.index.spilled > 0 and spilled.index.loaded > 0
    assert spilled.cap.point_count.spilled > 0 and spilled.cap.point_count.loaded > 0
    assert spilled.flags.pages["void"].spilled > 0  # the flags were paged too
    assert spilled.guard.cells.spilled > 0 and spilled.guard.cells.loaded > 0
    assert spilled.guard._hit_scans.spilled > 0 and spilled.guard._last_scan.loaded > 0
    assert alone.void.any() and alone.held_out_void.any() and alone.guarded.any()
    np.testing.assert_array_equal(alone.void, spilled.void)
    np.testing.assert_array_equal(alone.held_out_void, spilled.held_out_void)
    np.testing.assert_array_equal(alone.guard.free_scans, spilled.guard.free_scans)
    np.testing.assert_array_equal(alone.guarded, spilled.guarded)
    one, other = alone.result(), spilled.result()
    assert (one.mos & one.guarded).any() and (one.mos & ~one.guarded).any()
    for name in ("points", "moving", "void", "guarded", "held_out_void", "voxel", "mos"):
        np.testing.assert_array_equal(getattr(one, name), getattr(other, name))
    np.testing.assert_array_equal(
        alone.cap.point_count.to_array(), spilled.cap.point_count.to_array()
    )
    labels = [moving for _, moving in spilled.scan_labels()]
    for (_, expected), got in zip(alone.scan_labels(), labels):
        np.testing.assert_array_equal(expected, got)
