"""Sparse voxel neighbourhoods and the submanifold 3x3x3 convolution, in plain PyTorch.

Neighbours are found from sorted int64 voxel keys and ``searchsorted``. The 27 kernel offsets
follow spconv's KRSC kernel layout: column ``k = (dx + 1) * 9 + (dy + 1) * 3 + (dz + 1)`` holds the
voxel at offset (dx, dy, dz) along (x, y, z) of ``grid_coord``, and it is multiplied by
``weight[:, dx + 1, dy + 1, dz + 1, :]`` (weights are (out, 3, 3, 3, in) as official checkpoints
store them). This is a cross-correlation, like ``torch.nn.functional.conv3d``.
"""

from __future__ import annotations

import math

import torch
from torch import nn

from mambamos.ops.gradients import needs_grad

OFFSETS = torch.tensor(
    [[dx, dy, dz] for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)]
)


def _keys(grid_coord: torch.Tensor, batch: torch.Tensor, extent: torch.Tensor) -> torch.Tensor:
    """Mixed-radix int64 key of (batch, x, y, z); coordinates shifted by +1 so offsets stay >= 0."""
    g = grid_coord.long() + 1
    return ((batch.long() * extent[0] + g[:, 0]) * extent[1] + g[:, 1]) * extent[2] + g[:, 2]


def _lookup(grid_coord: torch.Tensor, batch: torch.Tensor, offsets: torch.Tensor) -> torch.Tensor:
    """(N, len(offsets)) index of the voxel at each offset, N where there is none."""
    n = grid_coord.shape[0]
    extent = grid_coord.long().amax(dim=0) + 3
    sorted_keys, sort_index = torch.sort(_keys(grid_coord, batch, extent))
    k = offsets.shape[0]
    query = _keys(
        (grid_coord.long()[:, None, :] + offsets[None]).reshape(-1, 3),
        batch.repeat_interleave(k),
        extent,
    )
    pos = torch.searchsorted(sorted_keys, query).clamp_max(n - 1)
    found = sorted_keys[pos] == query
    return torch.where(found, sort_index[pos], torch.full_like(pos, n)).view(n, k)


def _hashable(grid_coord: torch.Tensor, batch: torch.Tensor) -> bool:
    """Whether the compiled hash lookup applies: CPU tensors whose keys fit its 20 bits per axis
    (coordinates + 1 in [0, 2^20)) and 3 batch bits."""
    if grid_coord.device.type != "cpu" or batch.device.type != "cpu":
        return False
    return bool(
        grid_coord.min() >= 0
        and grid_coord.max() < (1 << 20) - 2
        and batch.min() >= 0
        and batch.max() < 8
    )


def neighbour_pairs(
    grid_coord: torch.Tensor, batch: torch.Tensor
) -> list[tuple[torch.Tensor, torch.Tensor] | None]:
    """Per kernel offset k, (output rows, input rows) of the voxel pairs at that offset; None
    for the centre (k = 13, every voxel itself). Only the 13 offsets before the centre are
    looked up: offset 26 - k is offset k with the roles of the two voxels exchanged. On the CPU
    a compiled hash lookup (:mod:`mambamos.ops.neighbour_hash`) finds the same pairs."""
    n = grid_coord.shape[0]
    empty = torch.zeros(0, dtype=torch.long, device=grid_coord.device)
    if n == 0:
        return [None if k == 13 else (empty, empty) for k in range(27)]
    pairs: list = [None] * 27
    if _hashable(grid_coord, batch):
        from mambamos.ops.neighbour_hash import lower_neighbours  # imports numba

        found = lower_neighbours(
            grid_coord.long().contiguous().numpy(),
            batch.long().contiguous().numpy(),
            OFFSETS[:13].numpy(),
        )
        rows, sources = torch.from_numpy(found[0]), torch.from_numpy(found[1])
        starts = found[2].tolist()
        for k in range(13):
            pair = (rows[starts[k] : starts[k + 1]], sources[starts[k] : starts[k + 1]])
            pairs[k], pairs[26 - k] = pair, pair[::-1]
        return pairs
    return neighbour_pairs_torch(grid_coord, batch)


def neighbour_pairs_torch(
    grid_coord: torch.Tensor, batch: torch.Tensor
) -> list[tuple[torch.Tensor, torch.Tensor] | None]:
    """:func:`neighbour_pairs` by ``searchsorted`` over sorted keys (any device)."""
    n = grid_coord.shape[0]
    pairs: list = [None] * 27
    table = _lookup(grid_coord, batch, OFFSETS[:13].to(grid_coord.device))
    for k in range(13):
        rows = torch.nonzero(table[:, k] < n).squeeze(1)
        sources = table[rows, k]
        pairs[k] = (rows, sources)
        pairs[26 - k] = (sources, rows)
    return pairs


class SubMConv3d(nn.Module):
    """Submanifold 3x3x3 sparse convolution with spconv's parameter names and weight layout."""

    def __init__(self, in_channels: int, out_channels: int, bias: bool = True):
        super().__init__()
        self.in_channels = in_channels
        self.out_channels = out_channels
        self.weight = nn.Parameter(torch.zeros(out_channels, 3, 3, 3, in_channels))
        if bias:
            self.bias = nn.Parameter(torch.zeros(out_channels))
        else:
            self.register_parameter("bias", None)
        self.reset_parameters()

    def reset_parameters(self) -> None:
        fan_in = 27 * self.in_channels
        bound = 1.0 / math.sqrt(fan_in)
        nn.init.uniform_(self.weight, -bound, bound)
        if self.bias is not None:
            nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, feat: torch.Tensor, pairs: list) -> torch.Tensor:
        """``feat`` (N, in) and the level's :func:`neighbour_pairs` -> (N, out)."""
        kernels = self.weight.reshape(self.out_channels, 27, self.in_channels)
        if not needs_grad(feat, self.weight, self.bias):
            # In place, and index_select (a row copy) instead of advanced indexing (element by
            # element): 0.12 -> 0.08 CPU s on a KITTI-360 window's finest level (70k voxels,
            # 16 channels). A numba loop over an (N, 27) neighbour table was no faster there
            # and twice as slow at 32 channels; BLAS's small matmuls do well.
            out = feat @ kernels[:, 13].t()
            if self.bias is not None:
                out += self.bias
            for k, pair in enumerate(pairs):
                if pair is not None and pair[0].numel():
                    out.index_add_(0, pair[0], feat.index_select(0, pair[1]) @ kernels[:, k].t())
            return out
        out = feat @ kernels[:, 13].t()
        if self.bias is not None:
            out = out + self.bias
        for k, pair in enumerate(pairs):
            if pair is None or pair[0].numel() == 0:
                continue
            rows, sources = pair
            out = out.index_add(0, rows, feat[sources] @ kernels[:, k].t())
        return out

    def extra_repr(self) -> str:
        return (
            f"{self.in_channels}, {self.out_channels}, kernel_size=3, bias={self.bias is not None}"
        )
