"""Sparse voxel neighbourhoods and the submanifold 3x3x3 convolution, in plain PyTorch.

The neighbour table is built from sorted int64 voxel keys and ``searchsorted``. Its 27 columns
follow spconv's KRSC kernel layout: column ``k = (dx + 1) * 9 + (dy + 1) * 3 + (dz + 1)`` holds the
voxel at offset (dx, dy, dz) along (x, y, z) of ``grid_coord``, and it is multiplied by
``weight[:, dx + 1, dy + 1, dz + 1, :]`` (weights are (out, 3, 3, 3, in) as official checkpoints
store them). This is a cross-correlation, like ``torch.nn.functional.conv3d``.
"""

from __future__ import annotations

import math

import torch
from torch import nn

OFFSETS = torch.tensor([[dx, dy, dz] for dx in (-1, 0, 1) for dy in (-1, 0, 1) for dz in (-1, 0, 1)])


def _keys(grid_coord: torch.Tensor, batch: torch.Tensor, extent: torch.Tensor) -> torch.Tensor:
    """Mixed-radix int64 key of (batch, x, y, z); coordinates shifted by +1 so offsets stay >= 0."""
    g = grid_coord.long() + 1
    return ((batch.long() * extent[0] + g[:, 0]) * extent[1] + g[:, 1]) * extent[2] + g[:, 2]


def neighbour_table(grid_coord: torch.Tensor, batch: torch.Tensor) -> torch.Tensor:
    """(N, 27) index of each voxel's neighbour at every kernel offset, N where there is none.

    Voxels must be unique per (batch, grid_coord).
    """
    n = grid_coord.shape[0]
    device = grid_coord.device
    if n == 0:
        return torch.zeros(0, 27, dtype=torch.long, device=device)
    extent = grid_coord.long().amax(dim=0) + 3
    keys = _keys(grid_coord, batch, extent)
    sorted_keys, sort_index = torch.sort(keys)
    offsets = OFFSETS.to(device)
    query = _keys((grid_coord.long()[:, None, :] + offsets[None]).reshape(-1, 3),
                  batch.repeat_interleave(27), extent)
    pos = torch.searchsorted(sorted_keys, query).clamp_max(n - 1)
    found = sorted_keys[pos] == query
    table = torch.where(found, sort_index[pos], torch.full_like(pos, n))
    return table.view(n, 27)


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

    def forward(self, feat: torch.Tensor, table: torch.Tensor) -> torch.Tensor:
        """``feat`` (N, in) and a :func:`neighbour_table` (N, 27) -> (N, out)."""
        padded = torch.cat([feat, feat.new_zeros(1, feat.shape[1])], dim=0)
        kernels = self.weight.reshape(self.out_channels, 27, self.in_channels)
        out = feat.new_zeros(feat.shape[0], self.out_channels)
        for k in range(27):
            out = out + padded[table[:, k]] @ kernels[:, k].t()
        if self.bias is not None:
            out = out + self.bias
        return out

    def extra_repr(self) -> str:
        return f"{self.in_channels}, {self.out_channels}, kernel_size=3, bias={self.bias is not None}"
