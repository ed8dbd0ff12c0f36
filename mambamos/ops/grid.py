"""Voxel grid sampling of a (multi-scan, possibly batched) point cloud, as Pointcept's GridSample."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch


@dataclass
class GridSampled:
    """Result of :func:`grid_sample`.

    ``index`` picks one raw point per voxel (the voxel order is sorted by (batch, voxel key));
    ``inverse`` maps every raw point to its voxel; ``grid_coord`` is ``floor(coord / size)`` minus
    the per-sample minimum, so it is >= 0.
    """

    index: torch.Tensor
    inverse: torch.Tensor
    grid_coord: torch.Tensor
    counts: torch.Tensor


def grid_coordinates(
    coord: torch.Tensor, grid_size: float, batch: torch.Tensor | None = None
) -> torch.Tensor:
    """``floor(coord / grid_size)`` shifted so that each batch sample starts at 0."""
    cells = torch.floor(coord / grid_size).long()
    if batch is None or batch.numel() == 0:
        return cells - cells.min(dim=0).values if cells.numel() else cells
    size = int(batch.max()) + 1
    mins = torch.full((size, 3), torch.iinfo(torch.long).max, dtype=torch.long, device=coord.device)
    mins = mins.scatter_reduce(0, batch[:, None].expand(-1, 3), cells, reduce="amin")
    return cells - mins[batch]


def voxel_key(grid_coord: torch.Tensor, batch: torch.Tensor | None = None) -> torch.Tensor:
    """One int64 per (batch, voxel): 20 bits per axis, batch above them."""
    g = grid_coord.long()
    if bool((g < 0).any()) or bool((g >= 1 << 20).any()):
        raise ValueError("grid coordinates must lie in [0, 2^20) to be hashed")
    key = (g[:, 0] << 40) | (g[:, 1] << 20) | g[:, 2]
    if batch is not None:
        key = key | (batch.long() << 60)
    return key


MODES = ("random", "first", "scan")


def scan_uniform_order(
    coord: torch.Tensor,
    grid_size: float,
    scans: torch.Tensor,
    generator: torch.Generator | None = None,
) -> torch.Tensor:
    """A permutation of the points whose first member in each voxel is drawn uniformly over the
    scans that hit the voxel (then uniformly over that scan's points there), not over its points.

    A random member favours the scan that sampled a voxel densely: on keyframes metres apart
    a surface beside the sensor holds many points of the current scan and a few of the earlier
    ones, so it would show as new (``tn = 0``) although every scan saw it (issue 26)."""
    cells = torch.floor(coord / grid_size).long()
    # (voxel, scan) groups; the wrap-around of the product only merges groups by rare accident,
    # which changes which member represents a voxel, never which voxel a point belongs to.
    key = (cells[:, 0] * 73856093) ^ (cells[:, 1] * 19349663) ^ (cells[:, 2] * 83492791)
    _, group = torch.unique(key * 16 + scans.long(), return_inverse=True)
    groups = int(group.max()) + 1 if group.numel() else 0
    group_rank = torch.randperm(groups, generator=generator)[group]
    point_rank = torch.randperm(coord.shape[0], generator=generator)
    return torch.argsort(group_rank * coord.shape[0] + point_rank)


def grid_sample(
    coord: torch.Tensor,
    grid_size: float,
    batch: torch.Tensor | None = None,
    mode: str = "random",
    generator: torch.Generator | None = None,
    scans: torch.Tensor | None = None,
) -> GridSampled:
    """Keep one point per voxel: a random member (``mode="random"``, the training rule), the
    first one in input order (``mode="first"``) or a member of a random scan among those in the
    voxel (``mode="scan"``, needs ``scans``, each point's scan: ``scan_uniform_order``). CPU
    tensors take the compiled loops of :mod:`mambamos.ops.voxelize` (a hash of the voxel keys
    and a sort of the distinct voxels only, instead of ``torch.unique`` over every point: the
    same outputs bit for bit), others :func:`grid_sample_torch`."""
    if coord.dim() != 2 or coord.shape[1] != 3:
        raise ValueError(f"coord must be (N, 3), got {tuple(coord.shape)}")
    if batch is not None and batch.numel() and int(batch.max()) >= 8:
        raise ValueError("grid_sample hashes at most 8 batch samples at once")
    if mode not in MODES:
        raise ValueError(f"unknown grid-sample mode {mode!r}")
    if mode == "scan" and (scans is None or scans.shape[0] != coord.shape[0]):
        raise ValueError("mode 'scan' needs the scan of every point (scans)")
    if coord.device.type != "cpu" or coord.dtype != torch.float32 or coord.shape[0] == 0:
        return grid_sample_torch(coord, grid_size, batch, mode, generator, scans)
    from mambamos.ops.voxelize import cell_bounds, sample_voxels  # imports numba

    samples = 0 if batch is None or batch.numel() == 0 else int(batch.max()) + 1
    batch_array = np.zeros(0, np.int64) if samples == 0 else batch.long().contiguous().numpy()
    coord_array, size = coord.contiguous().numpy(), np.float32(grid_size)
    mins, maxs = cell_bounds(coord_array, size, batch_array, samples)
    if int((maxs - mins).max()) >= 1 << 20:
        raise ValueError("grid coordinates must lie in [0, 2^20) to be hashed")
    perm = _order(coord, grid_size, mode, generator, scans)
    index, inverse, counts, grid_coord = sample_voxels(
        coord_array, size, batch_array, samples, mins, perm.numpy()
    )
    return GridSampled(
        index=torch.from_numpy(index),
        inverse=torch.from_numpy(inverse),
        grid_coord=torch.from_numpy(grid_coord),
        counts=torch.from_numpy(counts),
    )


def _order(coord, grid_size, mode, generator, scans) -> torch.Tensor:
    """The order whose first member of each voxel is kept; the same stream on both paths."""
    n = coord.shape[0]
    if mode == "random":
        return torch.randperm(n, generator=generator).to(coord.device)
    if mode == "first":
        return torch.arange(n, device=coord.device)
    if mode == "scan":
        return scan_uniform_order(coord.cpu(), grid_size, scans.cpu(), generator).to(coord.device)
    raise ValueError(f"unknown grid-sample mode {mode!r}")


def grid_sample_torch(
    coord: torch.Tensor,
    grid_size: float,
    batch: torch.Tensor | None = None,
    mode: str = "random",
    generator: torch.Generator | None = None,
    scans: torch.Tensor | None = None,
) -> GridSampled:
    """:func:`grid_sample` in torch operations (any device; the reference of the compiled path)."""
    grid_coord = grid_coordinates(coord, grid_size, batch)
    key = voxel_key(grid_coord, batch)
    perm = _order(coord, grid_size, mode, generator, scans)
    unique, inverse, counts = torch.unique(
        key, sorted=True, return_inverse=True, return_counts=True
    )
    # For each voxel, the member that comes first in `perm` order.
    rank = torch.empty_like(perm)
    rank[perm] = torch.arange(perm.numel(), device=perm.device)
    best = torch.full((unique.numel(),), perm.numel(), dtype=torch.long, device=key.device)
    best = best.scatter_reduce(0, inverse, rank, reduce="amin")
    index = perm[best]
    return GridSampled(index=index, inverse=inverse, grid_coord=grid_coord[index], counts=counts)
