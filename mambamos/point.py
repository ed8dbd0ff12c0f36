"""The ``Point`` structure carried through the network (after Point Transformer V3's ``Point``)."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch

from mambamos.ops.serialization import ORDERS, encode, orders_and_inverses, serialization_depth
from mambamos.ops.sparse import neighbour_pairs


@dataclass
class Point:
    """A batch of voxelized multi-scan points at one level of the U-Net.

    ``coord`` (N, 3) metres, ``grid_coord`` (N, 3) int64 >= 0, ``batch`` (N,) sample index
    (sorted or not), ``tn`` (N,) scan index (0 is the current scan), ``feat`` (N, C).
    ``num_scans`` is the window length F; ``bt = num_scans * batch + tn`` groups single scans.
    Serialized codes/orders/inverses are (k, N), one row per entry of ``order_names``.
    ``cpe_input``, when set, is what the next block's positional encoding convolves instead of
    ``feat`` (the official unpooling quirk: only the projected skip features).
    """

    coord: torch.Tensor
    grid_coord: torch.Tensor
    batch: torch.Tensor
    tn: torch.Tensor
    feat: torch.Tensor
    num_scans: int
    order_names: tuple[str, ...] = ORDERS
    serialized_depth: int = 0
    serialized_code: torch.Tensor | None = None
    serialized_order: torch.Tensor | None = None
    serialized_inverse: torch.Tensor | None = None
    cpe_input: torch.Tensor | None = None
    pooling_parent: "Point | None" = None
    pooling_inverse: torch.Tensor | None = None
    _neighbours: list | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return self.coord.shape[0]

    @property
    def batch_size(self) -> int:
        return int(self.batch.max()) + 1 if self.batch.numel() else 0

    @property
    def bt(self) -> torch.Tensor:
        """Single-scan group id: ``T * batch + tn`` with T = ``num_scans`` (or more, should a
        scan index exceed it), so that every (sample, scan) pair has its own id."""
        scans = max(self.num_scans, int(self.tn.max()) + 1 if self.tn.numel() else 1)
        return self.batch * scans + self.tn

    def fresh(self) -> "Point":
        """A new Point with the same input fields and nothing derived (the model never
        modifies the Point it is given)."""
        return Point(
            coord=self.coord,
            grid_coord=self.grid_coord,
            batch=self.batch,
            tn=self.tn,
            feat=self.feat,
            num_scans=self.num_scans,
            order_names=self.order_names,
        )

    def to(self, device: torch.device) -> "Point":
        """The same input fields on ``device`` (nothing derived, as ``fresh``)."""
        return Point(
            coord=self.coord.to(device),
            grid_coord=self.grid_coord.to(device),
            batch=self.batch.to(device),
            tn=self.tn.to(device),
            feat=self.feat.to(device),
            num_scans=self.num_scans,
            order_names=self.order_names,
        )

    def serialize(self, order_names: tuple[str, ...] | None = None) -> "Point":
        """Compute codes, orders and inverses for ``order_names`` (in this order)."""
        if order_names is not None:
            self.order_names = tuple(order_names)
        self.serialized_depth = serialization_depth(self.grid_coord)
        codes = torch.stack(
            [
                encode(self.grid_coord, self.batch, self.serialized_depth, name)
                for name in self.order_names
            ]
        )
        self.set_codes(codes)
        return self

    def set_codes(self, codes: torch.Tensor) -> None:
        self.serialized_code = codes
        self.serialized_order, self.serialized_inverse = orders_and_inverses(codes)

    def neighbours(self) -> list:
        """The submanifold neighbour pairs of this level (see ``sparse.neighbour_pairs``),
        built once and shared by the encoder and decoder blocks of the level."""
        if self._neighbours is None:
            self._neighbours = neighbour_pairs(self.grid_coord, self.batch)
        return self._neighbours
