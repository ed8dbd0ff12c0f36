"""Space-filling-curve codes, orders and grid sampling."""

from __future__ import annotations

import pytest
import torch

from mambamos.ops.grid import grid_sample
from mambamos.ops.serialization import (
    ORDERS,
    encode,
    hilbert_key,
    orders_and_inverses,
    serialization_depth,
    z_order_key,
)


def full_grid(depth: int) -> torch.Tensor:
    side = torch.arange(1 << depth)
    return torch.stack(torch.meshgrid(side, side, side, indexing="ij"), dim=-1).reshape(-1, 3)


@pytest.mark.parametrize("order", ORDERS)
@pytest.mark.parametrize("depth", [1, 2, 4])
def test_codes_are_bijections_on_the_grid(order, depth):
    grid = full_grid(depth)
    codes = encode(grid, None, depth, order)
    assert torch.equal(torch.sort(codes).values, torch.arange(grid.shape[0]))


@pytest.mark.parametrize("depth", [1, 2, 3, 4])
def test_consecutive_hilbert_codes_are_face_neighbours(depth):
    grid = full_grid(depth)
    walk = grid[torch.argsort(hilbert_key(grid, depth))]
    steps = (walk[1:] - walk[:-1]).abs().sum(dim=1)
    assert torch.all(steps == 1)


def test_z_order_bit_layout():
    # x at bit 3i+2, y at 3i+1, z at 3i.
    grid = torch.tensor([[1, 0, 0], [0, 1, 0], [0, 0, 1], [2, 0, 0], [3, 3, 3]])
    assert z_order_key(grid, 2).tolist() == [4, 2, 1, 32, 63]


@pytest.mark.parametrize("curve", ["z", "hilbert"])
def test_transposed_variant_is_code_of_swapped_grid(curve):
    gen = torch.Generator().manual_seed(1)
    grid = torch.randint(0, 50, (300, 3), generator=gen)
    depth = serialization_depth(grid)
    swapped = grid[:, [1, 0, 2]]
    assert torch.equal(
        encode(grid, None, depth, f"{curve}-trans"), encode(swapped, None, depth, curve)
    )


def test_depth_rule_and_batch_bits():
    assert serialization_depth(torch.tensor([[0, 0, 7]])) == 3  # 7 -> 3 bits (MambaMOS rule)
    assert serialization_depth(torch.tensor([[0, 0, 8]])) == 4
    grid = torch.tensor([[1, 2, 3], [1, 2, 3]])
    batch = torch.tensor([0, 1])
    codes = encode(grid, batch, 2, "z")
    assert codes[1] - codes[0] == 1 << 6
    with pytest.raises(ValueError):
        encode(grid, batch, 17, "z")


def test_orders_and_inverses():
    codes = torch.tensor([[5, 1, 9, 3], [0, 3, 2, 1]])
    order, inverse = orders_and_inverses(codes)
    for k in range(2):
        assert torch.equal(codes[k][order[k]], torch.sort(codes[k]).values)
        assert torch.equal(order[k][inverse[k]], torch.arange(4))


def test_grid_sample_keeps_one_point_per_voxel():
    gen = torch.Generator().manual_seed(0)
    coord = torch.rand(2000, 3, generator=gen) * 2.0 - 1.0
    sampled = grid_sample(coord, 0.25, mode="random", generator=gen)
    assert sampled.index.numel() <= 8**3
    assert (sampled.grid_coord >= 0).all()
    keys = sampled.grid_coord[:, 0] * 64 + sampled.grid_coord[:, 1] * 8 + sampled.grid_coord[:, 2]
    assert keys.unique().numel() == keys.numel()
    # every raw point maps to the voxel of the point kept for it
    cells = torch.floor(coord / 0.25).long()
    cells = cells - cells.min(0).values
    assert torch.equal(cells, sampled.grid_coord[sampled.inverse])
    first = grid_sample(coord, 0.25, mode="first")
    # "first" keeps the lowest-index member of each voxel
    lowest = torch.full((first.index.numel(),), coord.shape[0]).scatter_reduce(
        0, first.inverse, torch.arange(coord.shape[0]), reduce="amin"
    )
    assert torch.equal(first.index, lowest)


@pytest.mark.parametrize("depth", [1, 3, 9, 16])
def test_compiled_keys_are_the_torch_keys_exactly(depth):
    from mambamos.ops.serialization_compiled import hilbert_keys, z_order_keys

    grid = torch.randint(0, 1 << depth, (5000, 3), generator=torch.Generator().manual_seed(depth))
    for ix, iy, coords in ((0, 1, grid), (1, 0, grid[:, [1, 0, 2]])):
        assert torch.equal(
            torch.from_numpy(z_order_keys(grid.numpy(), depth, ix, iy)), z_order_key(coords, depth)
        )
        assert torch.equal(
            torch.from_numpy(hilbert_keys(grid.numpy(), depth, ix, iy)), hilbert_key(coords, depth)
        )
    batch = torch.randint(0, 3, (5000,), generator=torch.Generator().manual_seed(1))
    for order in ORDERS:  # encode takes the compiled keys on the CPU
        coords = grid[:, [1, 0, 2]] if order.endswith("-trans") else grid
        key = z_order_key(coords, depth) if order.startswith("z") else hilbert_key(coords, depth)
        assert torch.equal(encode(grid, batch, depth, order), (batch << (3 * depth)) | key)
