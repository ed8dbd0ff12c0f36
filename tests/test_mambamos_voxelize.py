"""The compiled CPU grid sample gives grid_sample_torch's outputs bit for bit."""

from __future__ import annotations

import pytest
import torch

from mambamos.ops.grid import grid_sample, grid_sample_torch


def lidar_like(n: int, seed: int) -> torch.Tensor:
    """Points at ranges 1-80 m around the origin with a ground plane: negative and positive
    coordinates, many points on voxel faces' float rounding edges at small grid sizes."""
    gen = torch.Generator().manual_seed(seed)
    angle = torch.rand(n, generator=gen) * 6.2832
    ranges = 1.0 + 79.0 * torch.rand(n, generator=gen) ** 2
    height = torch.where(
        torch.rand(n, generator=gen) < 0.5, torch.full((n,), -1.73), torch.randn(n, generator=gen)
    )
    return torch.stack([ranges * torch.cos(angle), ranges * torch.sin(angle), height], 1).float()


@pytest.mark.parametrize("grid_size", [0.25, 0.09, 0.1, 1.0 / 3.0])
@pytest.mark.parametrize("mode", ["random", "first"])
def test_compiled_grid_sample_equals_torch(grid_size, mode):
    coord = lidar_like(60_000, seed=int(grid_size * 1000))
    got = grid_sample(coord, grid_size, mode=mode, generator=torch.Generator().manual_seed(3))
    ref = grid_sample_torch(coord, grid_size, mode=mode, generator=torch.Generator().manual_seed(3))
    for name in ("index", "inverse", "grid_coord", "counts"):
        assert torch.equal(getattr(got, name), getattr(ref, name)), name
        assert getattr(got, name).dtype == torch.long


def test_compiled_grid_sample_with_batches_and_duplicates():
    coord = torch.cat([lidar_like(5_000, 1), lidar_like(5_000, 2)])
    coord = torch.cat([coord, coord[:3000]])  # repeated points: ties are broken by perm order
    batch = torch.cat([torch.zeros(5_000), torch.full((5_000,), 3), torch.ones(3000)]).long()
    for mode in ("random", "first"):
        got = grid_sample(coord, 0.2, batch, mode=mode, generator=torch.Generator().manual_seed(9))
        ref = grid_sample_torch(
            coord, 0.2, batch, mode=mode, generator=torch.Generator().manual_seed(9)
        )
        for name in ("index", "inverse", "grid_coord", "counts"):
            assert torch.equal(getattr(got, name), getattr(ref, name)), name


def test_compiled_grid_sample_refuses_what_torch_refuses():
    with pytest.raises(ValueError, match="2\\^20"):
        grid_sample(torch.tensor([[0.0, 0.0, 0.0], [3e5, 0.0, 0.0]]), 0.25)
    with pytest.raises(ValueError, match="mode"):
        grid_sample(torch.zeros(3, 3), 0.25, mode="middle")
    single = grid_sample(torch.ones(1, 3), 0.25)
    assert single.index.tolist() == [0] and single.counts.tolist() == [1]
