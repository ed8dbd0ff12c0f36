"""The MambaMOS block: ``x += CPE(x); x += DropPath(MSSM(LN(x))); x += DropPath(MLP(LN(x)))``."""

from __future__ import annotations

import torch
from torch import nn

from mambamos.blocks.mssm import MotionAwareStateSpaceModelBlock
from mambamos.ops.sparse import SubMConv3d
from mambamos.point import Point


class DropPath(nn.Module):
    """Stochastic depth on (N, C) features: drops whole points, as timm's DropPath does in PTv3."""

    def __init__(self, p: float = 0.0):
        super().__init__()
        self.p = p

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        if self.p == 0.0 or not self.training:
            return x
        keep = 1.0 - self.p
        mask = x.new_empty((x.shape[0],) + (1,) * (x.dim() - 1)).bernoulli_(keep)
        return x * mask / keep

    def extra_repr(self) -> str:
        return f"p={self.p}"


class MLP(nn.Module):
    def __init__(self, channels: int, hidden: int):
        super().__init__()
        self.fc1 = nn.Linear(channels, hidden)
        self.act = nn.GELU()
        self.fc2 = nn.Linear(hidden, channels)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.fc2(self.act(self.fc1(x)))


class Block(nn.Module):
    def __init__(
        self, channels: int, mlp_ratio: float = 4.0, drop_path: float = 0.0, **mssm_options
    ):
        super().__init__()
        # xCPE: submanifold conv (k=3, bias), Linear, LayerNorm; named cpe.0 / cpe.1 / cpe.2.
        self.cpe = nn.ModuleList(
            [SubMConv3d(channels, channels), nn.Linear(channels, channels), nn.LayerNorm(channels)]
        )
        self.norm1 = nn.Sequential(nn.LayerNorm(channels))
        self.attn = MotionAwareStateSpaceModelBlock(channels, **mssm_options)
        self.norm2 = nn.Sequential(nn.LayerNorm(channels))
        self.mlp = nn.Sequential(MLP(channels, int(channels * mlp_ratio)))
        self.drop_path = DropPath(drop_path) if drop_path > 0 else nn.Identity()

    def forward(self, point: Point, order_index: int) -> Point:
        conv_input = point.feat if point.cpe_input is None else point.cpe_input
        conv, linear, norm = self.cpe
        feat = point.feat + norm(linear(conv(conv_input, point.neighbours())))
        feat = feat + self.drop_path(self.attn(self.norm1(feat), point, order_index))
        feat = feat + self.drop_path(self.mlp(self.norm2(feat)))
        point.feat = feat
        point.cpe_input = None
        return point
