"""Submanifold convolution against dense conv3d and spconv; pooling and unpooling."""

from __future__ import annotations

import pytest
import torch
import torch.nn.functional as F

from mambamos.blocks.pooling import SerializedPooling, SerializedUnpooling
from mambamos.ops.sparse import SubMConv3d, neighbour_pairs
from mambamos.point import Point


def random_voxels(seed=0, side=7, count=120, batches=2):
    gen = torch.Generator().manual_seed(seed)
    grids, batch = [], []
    for b in range(batches):
        g = torch.unique(torch.randint(0, side, (count, 3), generator=gen), dim=0)
        grids.append(g)
        batch.append(torch.full((g.shape[0],), b))
    return torch.cat(grids), torch.cat(batch)


def test_neighbour_pairs_find_exactly_the_occupied_neighbours():
    grid, batch = random_voxels()
    pairs = neighbour_pairs(grid, batch)
    n = grid.shape[0]
    assert pairs[13] is None  # the centre offset is every voxel itself
    occupied = {(int(b), *map(int, g)): j for j, (g, b) in enumerate(zip(grid, batch))}
    for k in range(27):
        if k == 13:
            continue
        rows, sources = pairs[k]
        found = dict(zip(rows.tolist(), sources.tolist()))
        assert len(found) == len(rows)  # one neighbour per voxel and offset
        dx, dy, dz = k // 9 - 1, (k // 3) % 3 - 1, k % 3 - 1
        for i in range(n):
            key = (int(batch[i]), int(grid[i, 0]) + dx, int(grid[i, 1]) + dy, int(grid[i, 2]) + dz)
            assert found.get(i) == occupied.get(key)


def test_submconv_equals_dense_conv3d_on_active_voxels():
    grid, batch = random_voxels()
    torch.manual_seed(0)
    conv = SubMConv3d(5, 6)
    feat = torch.randn(grid.shape[0], 5)
    out = conv(feat, neighbour_pairs(grid, batch))
    dense = torch.zeros(2, 5, 7, 7, 7)
    dense[batch, :, grid[:, 0], grid[:, 1], grid[:, 2]] = feat
    weight = conv.weight.permute(0, 4, 1, 2, 3)  # (out, 3, 3, 3, in) -> (out, in, 3, 3, 3)
    expected = F.conv3d(dense, weight, conv.bias, padding=1)[
        batch, :, grid[:, 0], grid[:, 1], grid[:, 2]
    ]
    assert torch.allclose(out, expected, atol=1e-5)


def test_submconv_equals_spconv_with_the_same_weight():
    spconv = pytest.importorskip("spconv.pytorch")
    grid, batch = random_voxels(seed=3)
    torch.manual_seed(1)
    conv = SubMConv3d(4, 5)
    reference = spconv.SubMConv3d(4, 5, 3, bias=True, indice_key="cpe")
    assert tuple(reference.weight.shape) == tuple(conv.weight.shape)
    with torch.no_grad():
        reference.weight.copy_(conv.weight)
        reference.bias.copy_(conv.bias)
    feat = torch.randn(grid.shape[0], 4)
    sparse = spconv.SparseConvTensor(feat, torch.cat([batch[:, None], grid], 1).int(), [7, 7, 7], 2)
    expected = reference(sparse).features
    assert torch.allclose(conv(feat, neighbour_pairs(grid, batch)), expected, atol=1e-5)


def make_point(seed=0):
    grid, batch = random_voxels(seed=seed, side=16, count=400)
    gen = torch.Generator().manual_seed(seed)
    n = grid.shape[0]
    point = Point(
        coord=grid.float() * 0.1 + 0.05,
        grid_coord=grid,
        batch=batch,
        tn=torch.randint(0, 3, (n,), generator=gen),
        feat=torch.randn(n, 8, generator=gen),
        num_scans=3,
    )
    return point.serialize()


def test_pooling_then_unpooling_restores_the_fine_level():
    point = make_point()
    fine_order = point.serialized_order.clone()
    fine_codes = point.serialized_code.clone()
    pool = SerializedPooling(8, 12).eval()
    coarse = pool(point, torch.Generator().manual_seed(0))
    inverse = coarse.pooling_inverse
    # every fine voxel lies in its coarse voxel, coarse voxels are unique, codes are parents
    assert torch.equal(coarse.grid_coord[inverse], point.grid_coord >> 1)
    assert torch.equal(coarse.batch[inverse], point.batch)
    for k, name in enumerate(coarse.order_names):
        row = point.order_names.index(name)
        assert torch.equal(coarse.serialized_code[k][inverse], fine_codes[row] >> 3)
    # coarse feature = max over children of the projection (before BN/GELU), mean coordinate
    projected = pool.proj(point.feat)
    first = int(inverse[0])
    members = inverse == first
    assert torch.allclose(coarse.coord[first], point.coord[members].mean(0))
    expected = pool.act(pool.norm(projected[members].max(0).values[None]))[0]
    assert torch.allclose(coarse.feat[first], expected, atol=1e-5)
    unpool = SerializedUnpooling(12, 8, 6).eval()
    fine = unpool(coarse)
    assert fine is point and fine.feat.shape == (len(point), 6)
    assert torch.equal(fine.serialized_order, fine_order)
    # fine = proj_skip(fine features) + proj(coarse)[inverse]; the CPE input is the skip part only
    assert torch.allclose(fine.feat - fine.cpe_input, unpool.proj(coarse.feat)[inverse], atol=1e-6)


@pytest.mark.parametrize("bias", [True, False])
@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])
def test_inference_conv_equals_the_training_form_exactly(bias, dtype):
    # Under grad the out-of-place form runs (autograd); without, the in-place index_select
    # form: the same products summed in the same order, so the same bits.
    grid, batch = random_voxels(seed=5)
    torch.manual_seed(2)
    conv = SubMConv3d(6, 7, bias=bias).to(dtype)
    feat = torch.randn(grid.shape[0], 6, dtype=dtype)
    pairs = neighbour_pairs(grid, batch)
    reference = conv(feat, pairs)
    assert reference.requires_grad
    with torch.no_grad():
        inference = conv(feat, pairs)
    assert inference.dtype == dtype
    assert torch.equal(inference, reference.detach())


@pytest.mark.parametrize(
    "seed,side,count,batches", [(0, 7, 120, 2), (1, 40, 3000, 3), (2, 3, 30, 1)]
)
def test_hashed_neighbour_pairs_are_the_searchsorted_ones_exactly(seed, side, count, batches):
    from mambamos.ops.sparse import neighbour_pairs_torch

    grid, batch = random_voxels(seed=seed, side=side, count=count, batches=batches)
    order = torch.randperm(grid.shape[0], generator=torch.Generator().manual_seed(seed))
    grid, batch = grid[order], batch[order]  # voxels in no particular order, as after pooling
    got, ref = neighbour_pairs(grid, batch), neighbour_pairs_torch(grid, batch)
    for k in range(27):
        if k == 13:
            assert got[k] is None and ref[k] is None
            continue
        assert torch.equal(got[k][0], ref[k][0]) and torch.equal(got[k][1], ref[k][1]), k
