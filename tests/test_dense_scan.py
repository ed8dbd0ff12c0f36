"""A dense scan's free-space pass: ``chunk_samples`` does not change the result (issue 15).

Memory of the pass is measured by benchmarks/bench_big_scan.py. The seen voxels are marked in
a fixed table (issue 12); since the compiled ray loop (issue 12, round 4) holds no samples at
all, ``chunk_samples`` changes nothing, and small and huge values must count the same.
"""

import sys
from pathlib import Path

import numpy as np

from staticmap.integrator import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.keys import voxel_keys

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_big_scan import dense_scan  # noqa: E402


def free_counts(chunk_samples: int) -> np.ndarray:
    config = IntegratorConfig(chunk_samples=chunk_samples)
    scans = [dense_scan(20_000, k, seed=1) for k in range(2)]
    origins = [np.array([float(k), 0.0, 0.0]) for k in range(2)]
    world = [scan.points.astype(np.float64) + origin for scan, origin in zip(scans, origins)]
    keys = np.unique(np.concatenate([voxel_keys(w, config.voxel_size) for w in world]))
    space = FreeSpace(keys, config)
    for origin, points in zip(origins, world):
        space.add_scan(origin, points, voxel_keys(points, config.voxel_size))
    return space.free_scans


def test_merging_the_seen_voxels_of_a_dense_scan_changes_nothing():
    merged_often, merged_never = free_counts(10_000), free_counts(50_000_000)
    assert merged_never.sum() > 1000  # the scans do see tracked voxels free
    np.testing.assert_array_equal(merged_often, merged_never)
