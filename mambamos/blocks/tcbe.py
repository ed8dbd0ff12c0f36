"""TCBE, the Time Clue Bootstrapping Embedding: 1-D convolutions over the z-order sequence.

``f = GELU(BN(Conv1d(s + t2 + s * t1)))`` with ``s = GELU(Conv1d(x, y, z, i))``,
``t1 = GELU(Conv1d_{1->1}(tn + 1))`` (broadcast over channels) and
``t2 = GELU(Conv1d_{1->C}(tn + 1))``; every convolution has kernel 3, padding 1 and no bias. With ``num_scans`` set, a zero-initialised
:class:`~mambamos.blocks.window_context.WindowContext` adds each sample's scan presence (not in the
official model, whose state_dict names stay as they are).
"""

from __future__ import annotations

import torch
from torch import nn

from mambamos.blocks.pooling import batch_norm
from mambamos.blocks.window_context import WindowContext
from mambamos.ops.packing import packing
from mambamos.point import Point


def _conv(in_channels: int, out_channels: int) -> nn.Conv1d:
    return nn.Conv1d(in_channels, out_channels, kernel_size=3, padding=1, bias=False)


class TCBE(nn.Module):
    def __init__(
        self,
        in_channels: int = 5,
        embed_channels: int = 32,
        dropout: float = 0.3,
        num_scans: int | None = None,
    ):
        super().__init__()
        if in_channels < 2:
            raise ValueError("TCBE needs spatial channels plus the scan index as the last channel")
        self.stem = nn.Sequential(_conv(in_channels - 1, embed_channels), nn.GELU())
        self.tn_stem1 = nn.Sequential(_conv(1, 1), nn.GELU())
        self.tn_stem2 = nn.Sequential(_conv(1, embed_channels), nn.GELU())
        self.stem_final = nn.Sequential(
            _conv(embed_channels, embed_channels), batch_norm(embed_channels), nn.GELU()
        )
        self.dropout = nn.Dropout(dropout)
        if num_scans is not None:
            self.window_context = WindowContext(num_scans, embed_channels)

    def forward(self, point: Point) -> torch.Tensor:
        """Per-point embedding (N, C) of ``point.feat`` = [spatial..., tn], along order 0."""
        order = point.serialized_order[0]
        pack = packing(point.batch[order])
        feat = point.feat.index_select(0, order)
        spatial = pack.pad(feat[:, :-1]).transpose(1, 2)
        time = pack.pad(feat[:, -1:] + 1).transpose(1, 2)
        s = self.stem(spatial)
        fused = s + self.tn_stem2(time) + s * self.tn_stem1(time)
        out = self.dropout(self.stem_final(fused))
        out = pack.unpad(out.transpose(1, 2)).index_select(0, point.serialized_inverse[0])
        if hasattr(self, "window_context"):
            out = out + self.window_context(point.tn, point.batch)
        return out
