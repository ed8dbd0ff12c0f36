"""The MambaMOS U-Net (TCBE, 5 encoder and 4 decoder stages of MSSM blocks) and its 4-class head.

Module names reproduce the official ``DefaultSegmentorV2(MambaMOS)`` state_dict: ``seg_head``
first, then ``backbone.embedding``, ``backbone.enc.enc{s}.{down,block{i}}`` and
``backbone.dec.dec{s}.{up,block{i}}`` with the decoder registered from the deepest stage.
"""

from __future__ import annotations

import torch
from torch import nn

from mambamos.blocks.block import Block
from mambamos.blocks.pooling import SerializedPooling, SerializedUnpooling
from mambamos.blocks.tcbe import TCBE
from mambamos.blocks.window_context import WindowContext
from mambamos.point import Point
from mambamos.presets import ModelConfig


class Stage(nn.Module):
    """One U-Net stage: an optional ``down``/``up`` module, then ``block0``, ``block1``, ..."""

    def __init__(self, resample: tuple[str, nn.Module] | None, blocks: list[Block]):
        super().__init__()
        self.resample_name = None
        if resample is not None:
            self.resample_name = resample[0]
            self.add_module(*resample)
        for i, block in enumerate(blocks):
            self.add_module(f"block{i}", block)
        self.num_blocks = len(blocks)

    def forward(self, point: Point, generator: torch.Generator | None = None) -> Point:
        if self.resample_name == "down":
            point = self.down(point, generator)
        elif self.resample_name == "up":
            point = self.up(point)
        for i in range(self.num_blocks):
            point = getattr(self, f"block{i}")(point, i % len(point.order_names))
        return point


class MambaMOSBackbone(nn.Module):
    def __init__(self, config: ModelConfig):
        super().__init__()
        self.config = config
        mssm = dict(
            d_state=config.d_state,
            d_conv=config.d_conv,
            expand=config.expand,
            scan_backend=config.scan_backend,
            scan_chunk=config.scan_chunk,
        )
        self.embedding = TCBE(
            config.in_channels,
            config.enc_channels[0],
            config.tcbe_dropout,
            config.num_scans if config.window_context else None,
        )
        enc_rates = torch.linspace(0, config.drop_path, sum(config.enc_depths)).tolist()
        dec_rates = torch.linspace(0, config.drop_path, sum(config.dec_depths)).tolist()
        self.enc = nn.Module()
        for s, (depth, channels) in enumerate(zip(config.enc_depths, config.enc_channels)):
            rates = enc_rates[sum(config.enc_depths[:s]) : sum(config.enc_depths[: s + 1])]
            down = (
                None
                if s == 0
                else ("down", SerializedPooling(config.enc_channels[s - 1], channels))
            )
            blocks = [Block(channels, config.mlp_ratio, rates[i], **mssm) for i in range(depth)]
            self.enc.add_module(f"enc{s}", Stage(down, blocks))
        self.dec = nn.Module()
        dec_in = list(config.dec_channels[1:]) + [config.enc_channels[-1]]
        for s in reversed(range(len(config.dec_depths))):
            rates = dec_rates[sum(config.dec_depths[:s]) : sum(config.dec_depths[: s + 1])][::-1]
            channels = config.dec_channels[s]
            up = ("up", SerializedUnpooling(dec_in[s], config.enc_channels[s], channels))
            blocks = [
                Block(channels, config.mlp_ratio, rates[i], **mssm)
                for i in range(config.dec_depths[s])
            ]
            self.dec.add_module(f"dec{s}", Stage(up, blocks))

    def forward(self, point: Point, generator: torch.Generator | None = None) -> Point:
        point.serialize(self.config.orders)
        point.feat = self.embedding(point)
        for stage in self.enc.children():
            point = stage(point, generator)
        for stage in self.dec.children():
            point = stage(point, generator)
        return point


class MambaMOS(nn.Module):
    """Backbone plus ``seg_head`` (Linear to 4 classes). ``forward(point)`` -> logits (N, 4)."""

    def __init__(self, config: ModelConfig | None = None):
        super().__init__()
        self.config = config or ModelConfig()
        self.seg_head = nn.Linear(self.config.dec_channels[0], self.config.num_classes)
        self.backbone = MambaMOSBackbone(self.config)
        if self.config.head_context:  # not in the official layout; zero until trained
            self.head_window_context = WindowContext(
                self.config.num_scans,
                self.config.num_classes,
                absence=self.config.head_context_absence,
            )

    def forward(self, point: Point) -> torch.Tensor:
        generator = None
        if not self.training:  # the pooling order shuffles are seeded: eval outputs are repeatable
            generator = torch.Generator().manual_seed(self.config.order_seed)
        point = point.fresh()
        tn, batch = point.tn, point.batch  # the input voxels: the logits come back in their order
        logits = self.seg_head(self.backbone(point, generator).feat)
        if hasattr(self, "head_window_context"):
            logits = logits + self.head_window_context(tn, batch)
        return logits
