"""Keyframe windows: each voxel shows a random scan among those in it, not a random point.

On 2 Hz keyframes a surface beside the sensor holds many points of the current scan and a few of
the earlier ones; a random member shows it as new (tn = 0) nearly always (issue 26)."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest
import torch

from mambamos.data import representative_mode, window_to_point
from mambamos.ops.grid import grid_sample, grid_sample_torch


def dense_current_sparse_old(dense: int = 90, sparse: int = 1, scans: int = 4):
    """One 0.25 m voxel: ``dense`` points of scan 0, ``sparse`` of each earlier scan."""
    rng = np.random.default_rng(0)
    points = [
        rng.uniform(0.01, 0.24, (dense if i == 0 else sparse, 3)).astype(np.float32)
        for i in range(scans)
    ]
    return points


@pytest.mark.parametrize("mode, low, high", [("random", 0.85, 1.0), ("scan", 0.15, 0.35)])
def test_the_share_of_windows_showing_the_voxel_as_current(mode, low, high):
    points = dense_current_sparse_old()
    current = 0
    for seed in range(200):
        point, _ = window_to_point(
            points, grid_size=0.25, mode=mode, generator=torch.Generator().manual_seed(seed)
        )
        assert len(point.coord) == 1
        current += int(point.tn[0] == 0)
    assert low <= current / 200 <= high  # "scan": one in four scans


def test_scan_mode_keeps_one_point_per_voxel_and_maps_every_point():
    rng = np.random.default_rng(1)
    coord = torch.from_numpy(rng.uniform(-5, 5, (5000, 3)).astype(np.float32))
    scans = torch.from_numpy(rng.integers(0, 8, 5000))
    for sample in (grid_sample, grid_sample_torch):
        out = sample(
            coord, 0.5, mode="scan", generator=torch.Generator().manual_seed(3), scans=scans
        )
        cells = torch.floor(coord / 0.5).long()
        assert len(torch.unique(cells[out.index], dim=0)) == len(out.index)
        assert torch.equal(cells[out.index][out.inverse], cells)  # every point's own voxel
    compiled = grid_sample(
        coord, 0.5, mode="scan", generator=torch.Generator().manual_seed(3), scans=scans
    )
    reference = grid_sample_torch(
        coord, 0.5, mode="scan", generator=torch.Generator().manual_seed(3), scans=scans
    )
    assert torch.equal(compiled.index, reference.index)


def test_scan_mode_needs_the_scans():
    with pytest.raises(ValueError, match="scan of every point"):
        grid_sample(torch.zeros((3, 3)), 0.5, mode="scan")


def test_keyframe_windows_take_the_scan_rule_and_sweeps_the_point_rule():
    def scans(step):
        return [SimpleNamespace(timestamp=10.0 - step * i) for i in range(8)]

    assert representative_mode(scans(0.5)) == "scan"  # nuScenes keyframes
    assert representative_mode(scans(0.1)) == "random"  # 10 Hz sweeps
    start = [SimpleNamespace(timestamp=0.5), *[SimpleNamespace(timestamp=0.0)] * 7]
    assert representative_mode(start) == "scan"  # clamped at the sequence start
    assert representative_mode([SimpleNamespace(timestamp=0.0)] * 8) == "random"  # lone scan
    assert representative_mode([SimpleNamespace(timestamp=None)] * 2) == "random"
