"""The free-space pass over groups of tiles gives the one-pass void, held-out void and guard."""

import numpy as np
import pytest
from test_free_space_casting import _Helper
from test_free_space_casting import _integrated as integrated_wall

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator, tiles
from staticmap.integrator.tiles import FreeSpacePlan


def _integrated(tmp_path, budget, helper=None):
    # d_p 2 as in a build with estimated poses; a range that leaves some groups out of reach
    config = IntegratorConfig(holdout_every=3, pose_error=2, free_space_range=9.0,
                              free_space_tile_voxels=budget)
    return integrated_wall(tmp_path, helper, config)


@pytest.mark.parametrize("two_casters", [False, True])
def test_many_groups_give_the_one_pass_result(tmp_path, monkeypatch, two_casters):
    alone = _integrated(tmp_path / "one", budget=10**9)
    monkeypatch.setattr(tiles, "TILE_CELL_BITS", 2)  # 1.2 m tiles: many on a small scene
    integrator = VoxelMapIntegrator(alone.config.model_copy(
        update={"free_space_tile_voxels": 2000}), tmp_path / "plan")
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
