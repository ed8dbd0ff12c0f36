"""Building the network input from a window of scans (the interface training and labelling use)."""

from __future__ import annotations

from typing import Sequence as Seq

import numpy as np
import torch

from mambamos.grid import grid_sample
from mambamos.point import Point


def window_to_point(points: Seq[np.ndarray], intensities: Seq[np.ndarray | None] | None = None,
                    grid_size: float = 0.09, num_scans: int | None = None,
                    generator: torch.Generator | None = None, mode: str = "first",
                    ) -> tuple[Point, torch.Tensor]:
    """One window of F scans, already in the current scan's frame (``points[0]`` is the
    current scan, ``points[i]`` the i-th predecessor), to a voxelized :class:`Point`.

    Features are [x, y, z, intensity, tn] with tn = i. Returns the Point (batch index 0) and
    ``inverse`` (sum of scan sizes,): the voxel of every raw point, scans concatenated in order,
    so per-point logits are ``logits[inverse]``.
    """
    num_scans = len(points) if num_scans is None else num_scans
    if not points:
        raise ValueError("a window needs at least one scan")
    coords, feats = [], []
    for i, xyz in enumerate(points):
        xyz = np.asarray(xyz, dtype=np.float32).reshape(-1, 3)
        inten = None if intensities is None else intensities[i]
        inten = np.zeros(len(xyz), np.float32) if inten is None else np.asarray(inten, np.float32).reshape(-1)
        if len(inten) != len(xyz):
            raise ValueError(f"scan {i}: {len(inten)} intensities for {len(xyz)} points")
        coords.append(xyz)
        feats.append(np.column_stack([xyz, inten, np.full(len(xyz), i, np.float32)]))
    coord = torch.from_numpy(np.concatenate(coords))
    feat = torch.from_numpy(np.concatenate(feats))
    sampled = grid_sample(coord, grid_size, mode=mode, generator=generator)
    index = sampled.index
    point = Point(coord=coord[index], grid_coord=sampled.grid_coord, batch=torch.zeros(len(index), dtype=torch.long),
                  tn=feat[index, 4].long(), feat=feat[index], num_scans=num_scans)
    return point, sampled.inverse


def collate(points: Seq[Point]) -> Point:
    """Concatenate single-sample Points into one batch (batch index = position in the list)."""
    if not points:
        raise ValueError("nothing to collate")
    return Point(coord=torch.cat([p.coord for p in points]), grid_coord=torch.cat([p.grid_coord for p in points]),
                 batch=torch.cat([torch.full((len(p),), i, dtype=torch.long) for i, p in enumerate(points)]),
                 tn=torch.cat([p.tn for p in points]), feat=torch.cat([p.feat for p in points]),
                 num_scans=max(p.num_scans for p in points))
