"""Space-filling-curve codes of voxel grids: z-order, Hilbert, and their x/y-transposed variants.

Codes follow Pointcept's ``serialization/default.py``: ``code = batch << (3 * depth) | key`` where
``key`` interleaves the bits of (x, y, z) with x at bit 3i+2, y at 3i+1 and z at 3i (z-order), or
is Skilling's Hilbert index with x as the most significant dimension. The "-trans" variants swap
x and y before encoding. ``depth`` is ``int(grid_coord.max()).bit_length()`` as in MambaMOS.
"""

from __future__ import annotations

import torch

ORDERS = ("z", "z-trans", "hilbert", "hilbert-trans")
MAX_DEPTH = 16


def serialization_depth(grid_coord: torch.Tensor) -> int:
    """MambaMOS's depth rule: bits of the largest grid coordinate (at least 1)."""
    if grid_coord.numel() == 0:
        return 1
    return max(int(grid_coord.max()).bit_length(), 1)


def _interleave(x: torch.Tensor, y: torch.Tensor, z: torch.Tensor, depth: int) -> torch.Tensor:
    key = torch.zeros_like(x)
    for i in range(depth):
        key |= ((x >> i) & 1) << (3 * i + 2)
        key |= ((y >> i) & 1) << (3 * i + 1)
        key |= ((z >> i) & 1) << (3 * i)
    return key


def z_order_key(grid_coord: torch.Tensor, depth: int) -> torch.Tensor:
    """Morton key of (N, 3) non-negative integer coordinates that fit in ``depth`` bits."""
    g = grid_coord.long()
    return _interleave(g[:, 0], g[:, 1], g[:, 2], depth)


def hilbert_key(grid_coord: torch.Tensor, depth: int) -> torch.Tensor:
    """Hilbert index of (N, 3) coordinates (Skilling 2004, "Programming the Hilbert curve").

    The axes are undone from most to least significant bit, the transposed index is then
    interleaved like a Morton key and Gray-decoded along the whole bit string.
    """
    axes = [grid_coord[:, i].long().clone() for i in range(3)]
    q = 1 << (depth - 1)
    while q > 1:
        p = q - 1
        for i in range(3):
            high = (axes[i] & q) != 0
            # Where the bit is set, invert the low bits of axis 0; else exchange them with axis i.
            flip = torch.where(high, torch.full_like(axes[0], p), torch.zeros_like(axes[0]))
            swap = torch.where(high, torch.zeros_like(axes[0]), (axes[0] ^ axes[i]) & p)
            axes[0] = axes[0] ^ flip ^ swap
            if i:
                axes[i] = axes[i] ^ swap
        q >>= 1
    gray = _interleave(axes[0], axes[1], axes[2], depth)
    shift = 1
    while shift < 3 * depth:  # prefix XOR from the top bit: Gray code -> binary
        gray = gray ^ (gray >> shift)
        shift <<= 1
    return gray


def encode(
    grid_coord: torch.Tensor, batch: torch.Tensor | None, depth: int, order: str
) -> torch.Tensor:
    """Code of every voxel for one order, with the batch index above the 3*depth key bits
    (on the CPU from :mod:`mambamos.ops.serialization_compiled`, the same bits)."""
    if depth > MAX_DEPTH:
        raise ValueError(f"grid too large to serialize: depth {depth} > {MAX_DEPTH}")
    if order not in ORDERS:
        raise ValueError(f"unknown order {order!r}; expected one of {ORDERS}")
    if grid_coord.device.type == "cpu" and grid_coord.shape[0]:
        from mambamos.ops import serialization_compiled as compiled  # imports numba

        ix, iy = (1, 0) if order.endswith("-trans") else (0, 1)
        keys = compiled.z_order_keys if order.startswith("z") else compiled.hilbert_keys
        key = torch.from_numpy(keys(grid_coord.long().contiguous().numpy(), depth, ix, iy))
    else:
        coords = grid_coord[:, [1, 0, 2]] if order.endswith("-trans") else grid_coord
        key = z_order_key(coords, depth) if order.startswith("z") else hilbert_key(coords, depth)
    if batch is not None:
        if int(batch.max()).bit_length() + 3 * depth > 63 if batch.numel() else False:
            raise ValueError("batch index and depth do not fit in 63 bits")
        key = (batch.long() << (3 * depth)) | key
    return key


def orders_and_inverses(codes: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """For (k, N) codes: ``order[k]`` sorts the points, ``inverse[k]`` maps them back."""
    order = torch.argsort(codes, dim=1)
    inverse = torch.empty_like(order)
    arange = torch.arange(codes.shape[1], device=codes.device).expand_as(order)
    inverse.scatter_(1, order, arange)
    return order, inverse
