"""Building the network input from a window of scans (the interface training and labelling use)."""

from __future__ import annotations

from typing import Sequence as Seq

import numpy as np
import torch

from mambamos.ops.grid import grid_sample
from mambamos.point import Point

# Scans further apart than this are keyframes (nuScenes' 2 Hz), not sweeps (10 Hz).
KEYFRAME_PERIOD_S = 0.25


def keyframe_times(times) -> bool:
    """Whether scans at these times (seconds, any order of a window or a sequence) are
    keyframes: a median step of at least ``KEYFRAME_PERIOD_S`` between distinct times."""
    times = np.unique(np.asarray([] if times is None else times, dtype=np.float64))
    return len(times) > 1 and float(np.median(np.diff(times))) >= KEYFRAME_PERIOD_S


def representative_mode(scans: Seq) -> str:
    """How a window's voxels are represented: a random member (``"random"``, sweeps) or a
    member of a random scan among those in the voxel (``"scan"``, keyframes). Keyframes metres
    apart sample a surface beside the sensor densely in the current scan only; a random member
    then shows it as new (``mambamos.ops.grid.scan_uniform_order``, issue 26)."""
    times = [getattr(scan, "timestamp", None) for scan in scans]
    if any(t is None for t in times):
        return "random"
    return "scan" if keyframe_times(times) else "random"


def window_frames(frame: int, num_scans: int) -> list[int]:
    """Frames of the window ending at ``frame``: current first, clamped at the sequence start."""
    return [max(frame - i, 0) for i in range(num_scans)]


def read_window(sequence, frame: int, num_scans: int) -> list:
    """The scans of the window ending at ``frame`` (current scan first)."""
    return [sequence[i] for i in window_frames(frame, num_scans)]


def scans_to_current_frame(scans: Seq, poses: Seq[np.ndarray] | None = None) -> list[np.ndarray]:
    """Points of ``scans`` (``scans[0]`` the current one, then its predecessors) in the current
    scan's sensor frame, using ``poses`` (sensor to world, 4x4) or each scan's own ``pose``.
    Each is ``(points @ R.T + t).astype(float32)`` of its relative transform, computed in one
    compiled pass (:mod:`mambamos.ops.transform`: the same bits, no BLAS threads)."""
    from mambamos.ops.transform import transform_points  # imports numba

    poses = [scan.pose for scan in scans] if poses is None else list(poses)
    if any(pose is None for pose in poses):
        raise ValueError("every scan of a window needs a pose")
    to_current = np.linalg.inv(np.asarray(poses[0], dtype=np.float64))
    out = []
    for scan, pose in zip(scans, poses):
        transform = to_current @ np.asarray(pose, dtype=np.float64)
        out.append(transform_points(scan.points, transform))
    return out


def unit_intensity(values: np.ndarray | None, count: int) -> np.ndarray:
    """A scan's intensities as the network reads them: remission in [0, 1] (zeros when there are none).

    Scans promise [0, 1] (``staticmap.scan.Scan``), but files do not: nuScenes, converted to the KITTI
    layout, stores 0-255, and the network then saw features 255 times their trained range (v4 recalled
    37 % of nuscenes_0004's moving points with them, 78 % scaled; issue 26). A scan whose largest value
    exceeds 1 is taken as 8-bit (up to 255) or 16-bit (up to 65535) and scaled down; larger values by
    the scan's own maximum.
    """
    if values is None:
        return np.zeros(count, np.float32)
    values = np.asarray(values, np.float32).reshape(-1)
    top = float(values.max()) if len(values) else 0.0
    if top <= 1.0:
        return values
    return values / (255.0 if top <= 255.0 else 65535.0 if top <= 65535.0 else top)


def window_to_point(
    points: Seq[np.ndarray],
    intensities: Seq[np.ndarray | None] | None = None,
    grid_size: float = 0.09,
    num_scans: int | None = None,
    generator: torch.Generator | None = None,
    mode: str = "first",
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
    coords, intens, scan_index = [], [], []
    for i, xyz in enumerate(points):
        xyz = np.asarray(xyz, dtype=np.float32).reshape(-1, 3)
        inten = None if intensities is None else intensities[i]
        inten = unit_intensity(inten, len(xyz))
        if len(inten) != len(xyz):
            raise ValueError(f"scan {i}: {len(inten)} intensities for {len(xyz)} points")
        coords.append(xyz)
        intens.append(inten)
        scan_index.append(np.full(len(xyz), i, np.int64))
    coord = torch.from_numpy(np.concatenate(coords))
    scans = torch.from_numpy(np.concatenate(scan_index))
    sampled = grid_sample(coord, grid_size, mode=mode, generator=generator, scans=scans)
    index = sampled.index
    # Features of the kept points only (a window keeps ~7 % of its ~970k points).
    kept = coord.index_select(0, index)
    tn = scans.index_select(0, index)
    inten = torch.from_numpy(np.concatenate(intens)).index_select(0, index)
    feat = torch.cat([kept, inten[:, None], tn[:, None].float()], dim=1)
    point = Point(
        coord=kept,
        grid_coord=sampled.grid_coord,
        batch=torch.zeros(len(index), dtype=torch.long),
        tn=tn,
        feat=feat,
        num_scans=num_scans,
    )
    return point, sampled.inverse


def collate(points: Seq[Point]) -> Point:
    """Concatenate single-sample Points into one batch (batch index = position in the list)."""
    if not points:
        raise ValueError("nothing to collate")
    return Point(
        coord=torch.cat([p.coord for p in points]),
        grid_coord=torch.cat([p.grid_coord for p in points]),
        batch=torch.cat([torch.full((len(p),), i, dtype=torch.long) for i, p in enumerate(points)]),
        tn=torch.cat([p.tn for p in points]),
        feat=torch.cat([p.feat for p in points]),
        num_scans=max(p.num_scans for p in points),
    )
