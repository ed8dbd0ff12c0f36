"""Serialized pooling (stride 2 via ``code >> 3``) and unpooling, as in PTv3/MambaMOS."""

from __future__ import annotations

import torch
from torch import nn

from mambamos.point import Point


def batch_norm(channels: int) -> nn.BatchNorm1d:
    """The official BatchNorm1d settings (eps 1e-3, momentum 0.01)."""
    return nn.BatchNorm1d(channels, eps=1e-3, momentum=0.01)


class SerializedPooling(nn.Module):
    """Merge the 2x2x2 children of every coarse voxel: segment max of a linear projection,
    mean coordinate, head point's batch and scan index; the order rows are then shuffled
    (``shuffle_orders=True``, as in the official model, in training and evaluation)."""

    def __init__(self, in_channels: int, out_channels: int, shuffle_orders: bool = True):
        super().__init__()
        self.proj = nn.Linear(in_channels, out_channels)
        self.norm = nn.Sequential(batch_norm(out_channels))
        self.act = nn.Sequential(nn.GELU())
        self.shuffle_orders = shuffle_orders

    def forward(self, point: Point, generator: torch.Generator | None = None) -> Point:
        if point.serialized_code is None:
            raise ValueError("pooling needs a serialized Point")
        code = point.serialized_code >> 3
        _, cluster, counts = torch.unique(
            code[0], sorted=True, return_inverse=True, return_counts=True
        )
        members = torch.argsort(cluster, stable=True)
        starts = torch.cumsum(counts, 0) - counts
        head = members[starts]
        groups = counts.numel()

        projected = self.proj(point.feat)
        index = cluster[:, None].expand(-1, projected.shape[1])
        feat = projected.new_full((groups, projected.shape[1]), float("-inf"))
        feat = feat.scatter_reduce(0, index, projected, reduce="amax", include_self=False)
        coord = point.coord.new_zeros(groups, 3).index_add_(0, cluster, point.coord)
        coord = coord / counts[:, None].to(coord.dtype)

        code = code[:, head]
        if self.shuffle_orders:
            perm = torch.randperm(code.shape[0], generator=generator)
            code = code[perm.to(code.device)]
            names = tuple(point.order_names[int(i)] for i in perm)
        else:
            names = point.order_names
        pooled = Point(
            coord=coord,
            grid_coord=point.grid_coord[head] >> 1,
            batch=point.batch[head],
            tn=point.tn[head],
            feat=self.act(self.norm(feat)),
            num_scans=point.num_scans,
            order_names=names,
            serialized_depth=point.serialized_depth - 1,
            pooling_parent=point,
            pooling_inverse=cluster,
        )
        pooled.set_codes(code)
        return pooled


class SerializedUnpooling(nn.Module):
    """Back to the parent level: ``proj_skip(parent) + proj(coarse)[inverse]``."""

    def __init__(self, in_channels: int, skip_channels: int, out_channels: int):
        super().__init__()
        self.proj = nn.Sequential(
            nn.Linear(in_channels, out_channels), batch_norm(out_channels), nn.GELU()
        )
        self.proj_skip = nn.Sequential(
            nn.Linear(skip_channels, out_channels), batch_norm(out_channels), nn.GELU()
        )

    def forward(self, point: Point) -> Point:
        parent, inverse = point.pooling_parent, point.pooling_inverse
        if parent is None or inverse is None:
            raise ValueError("unpooling needs a Point made by SerializedPooling")
        coarse = self.proj(point.feat)
        skip = self.proj_skip(parent.feat)
        parent.feat = skip + coarse.index_select(0, inverse)
        parent.cpe_input = skip  # the official CPE of the next block sees only the skip branch
        return parent
