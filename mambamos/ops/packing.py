"""Packing serialized points into zero-padded (B, L, C) sequences and back."""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Packing:
    """Where each of N items (given in sequence order) goes in a (groups, length) padded layout."""

    group: torch.Tensor  # (N,) row of each item
    position: torch.Tensor  # (N,) column of each item
    groups: int
    length: int
    identity: bool = False  # a single group whose positions are 0..N-1

    def pad(self, values: torch.Tensor, fill: torch.Tensor | None = None) -> torch.Tensor:
        """(N, C) -> (groups, length, C), padding with ``fill`` (C,) or zeros."""
        shape = (self.groups, self.length, values.shape[1])
        if self.groups == 1 and self.length == values.shape[0] and self.identity:
            return values.unsqueeze(0)  # one full group in order: nothing to move
        if fill is None:
            out = values.new_zeros(shape)
        else:
            out = fill.to(values.dtype).expand(shape).clone()
        # Rows of the flat (groups * length, C) view: index_copy moves whole rows at once.
        return out.view(-1, shape[2]).index_copy(0, self.flat, values).view(shape)

    def unpad(self, padded: torch.Tensor) -> torch.Tensor:
        """(groups, length, C) -> (N, C) in the original item order."""
        if self.groups == 1 and self.identity:
            return padded[0, : self.length]
        return padded.reshape(-1, padded.shape[2]).index_select(0, self.flat)

    @property
    def flat(self) -> torch.Tensor:
        """(N,) row of each item in the flattened (groups * length) layout."""
        return self.group * self.length + self.position


def packing(group_of_item: torch.Tensor, groups: int | None = None) -> Packing:
    """Packing of items listed in sequence order into their groups; items keep their relative
    order inside a group and each group is padded at its tail to the longest group."""
    if group_of_item.numel() == 0:
        return Packing(group_of_item, group_of_item, groups or 0, 0)
    groups = int(group_of_item.max()) + 1 if groups is None else groups
    if group_of_item.device.type == "cpu":
        from mambamos.ops.packing_compiled import group_positions  # imports numba

        position, counts = (
            torch.from_numpy(a) for a in group_positions(group_of_item.long().numpy(), groups)
        )
        return Packing(group_of_item, position, groups, int(counts.max()), groups == 1)
    counts = torch.bincount(group_of_item, minlength=groups)
    starts = torch.cumsum(counts, 0) - counts
    order = torch.argsort(group_of_item, stable=True)
    position = torch.empty_like(group_of_item)
    position[order] = (
        torch.arange(group_of_item.numel(), device=group_of_item.device)
        - starts[group_of_item[order]]
    )
    identity = groups == 1
    return Packing(group_of_item, position, groups, int(counts.max()), identity)
