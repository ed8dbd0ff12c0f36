"""The compiled paths of ``add_scan`` give the former numpy forms' arrays bit for bit: voxel and
cell keys, ``np.unique``'s distinct keys and inverse, and the cap's kept points and state."""

import numpy as np
import pytest

from staticmap.integrator.cap import VoxelCap
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.keys import cell_keys, pack, voxel_coordinates, voxel_keys
from staticmap.integrator.unique import distinct_keys, unique_inverse
from staticmap.integrator.voxels import VoxelIndex


def street(rng, n=20_000, spread=30.0):
    """Points clustered as a LiDAR scan's are (runs of neighbours), some below zero, some
    exactly on voxel faces."""
    centres = rng.normal(0, spread, (n // 50, 3))
    points = (np.repeat(centres, 50, axis=0) + rng.normal(0, 0.3, (n, 3))).astype(np.float32)
    points[::97] = np.round(points[::97] * 10) / 10  # on faces: floor's edge cases
    return points


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_voxel_and_cell_keys_equal_the_numpy_packing(dtype):
    points = street(np.random.default_rng(1)).astype(dtype)
    assert (voxel_keys(points, 0.1) == pack(voxel_coordinates(points, 0.1))).all()
    edges = np.array([0.3, 0.3, 0.5])
    former = pack(voxel_coordinates(np.asarray(points, np.float64) / edges, 1.0))
    assert (cell_keys(points, edges) == former).all()
    assert len(voxel_keys(np.empty((0, 3), dtype), 0.1)) == 0


def test_keys_beyond_the_grid_raise_as_pack_does():
    with pytest.raises(ValueError, match="beyond"):
        voxel_keys(np.array([[0.0, 0.0, 2.0e5]]), 0.1)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_unique_inverse_is_numpys(seed):
    rng = np.random.default_rng(seed)
    keys = voxel_keys(street(rng, n=50_000 * (seed + 1)), 0.1)
    keys = np.r_[keys, rng.integers(-(2**62), 2**62, 1000)]  # far keys: other hash slots
    unique, inverse = np.unique(keys, return_inverse=True)
    mine, my_inverse = unique_inverse(keys)
    assert mine.dtype == np.int64 and (mine == unique).all()
    assert (my_inverse == inverse).all()
    assert (distinct_keys(keys) == unique).all()
    empty, empty_inverse = unique_inverse(np.empty(0, np.int64))
    assert len(empty) == len(empty_inverse) == 0


@pytest.mark.parametrize("cap,cells", [(12, 2), (3, 2), (0, 2), (5, 0), (0, 0), (20, 3), (4, 1)])
def test_cap_keep_equals_the_sort_based_form_scan_after_scan(tmp_path, cap, cells):
    config = IntegratorConfig(max_points_per_voxel=cap, cap_cells=cells)
    compiled = VoxelCap(config, tmp_path / "a")
    reference = VoxelCap(config, tmp_path / "b")
    rng = np.random.default_rng(cap * 10 + cells)
    index = VoxelIndex()
    for _ in range(6):  # scans that revisit the same voxels
        points = street(rng, n=10_000, spread=3.0)
        ids = index.insert(voxel_keys(points, config.voxel_size))
        # numbered by the caller or by ``keep`` itself (another numbering: the same points)
        numbered = np.unique(ids, return_inverse=True) if cells % 2 else None
        kept = compiled.keep(ids, points, len(index), numbered)
        assert (kept == reference.keep_sorted(ids, points, len(index))).all()
    assert (compiled.point_count.to_array() == reference.point_count.to_array()).all()
    assert (compiled.used.to_array() == reference.used.to_array()).all()
