"""Voxel keys: three signed 21-bit voxel coordinates packed into one int64.

Packing is linear per axis, so the key of a neighbour is the key plus a constant offset.
A scan's keys come from one compiled loop (``voxel_keys``: no (N, 3) float64 and int64
temporaries), the same keys as ``pack(voxel_coordinates(...))`` bit for bit.
"""

from __future__ import annotations

import itertools

import numpy as np

from mambamos.kernels import kernel

_BITS = 21
_OFFSET = 1 << (_BITS - 1)
_LIMIT = _OFFSET - 1
COORDINATE_LIMIT = _LIMIT  # the largest |voxel coordinate| a key holds
AXIS_STEPS = (1 << (2 * _BITS), 1 << _BITS, 1)  # key change of one voxel along x, y, z
X_SHIFT = 2 * _BITS  # key >> X_SHIFT: the packed x field (x + offset), monotone in the key


# Voxel coordinates as three integer arrays (i, j, k), one entry per voxel.
Axes = tuple[np.ndarray, np.ndarray, np.ndarray]


def column_index(points: np.ndarray, cell: float) -> tuple[np.ndarray, int]:
    """Each point's column (``cell``-metre xy cells) as an index 0..count-1, and the count."""
    columns = np.floor(np.asarray(points)[:, :2] / cell).astype(np.int64)
    unique, inverse = np.unique(columns[:, 0] * 1_000_003 + columns[:, 1], return_inverse=True)
    return inverse.reshape(-1), len(unique)


def voxel_coordinates(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """(N, 3) int64 voxel coordinates floor(point / voxel_size)."""
    return np.floor(np.asarray(points, dtype=np.float64) / voxel_size).astype(np.int64)


def pack(coordinates: np.ndarray) -> np.ndarray:
    """(N, 3) int64 voxel coordinates -> (N,) int64 keys; coordinates must fit 21 bits."""
    c = np.asarray(coordinates, dtype=np.int64)
    if c.size and (np.abs(c).max() > _LIMIT):
        raise ValueError(f"voxel coordinates beyond +-{_LIMIT} (the map is too large for the grid)")
    c = c + _OFFSET
    return (c[:, 0] << (2 * _BITS)) | (c[:, 1] << _BITS) | c[:, 2]


def pack_axes(i: np.ndarray, j: np.ndarray, k: np.ndarray) -> np.ndarray:
    """Keys of voxel coordinates given per axis (int64 arrays), without a range check."""
    return ((i + _OFFSET) << (2 * _BITS)) | ((j + _OFFSET) << _BITS) | (k + _OFFSET)


def unpack(keys: np.ndarray) -> np.ndarray:
    keys = np.asarray(keys, dtype=np.int64)
    mask = (1 << _BITS) - 1
    c = np.stack([(keys >> (2 * _BITS)) & mask, (keys >> _BITS) & mask, keys & mask], axis=1)
    return c - _OFFSET


def unpack_axes(keys: np.ndarray) -> Axes:
    """Voxel coordinates of ``keys`` per axis (contiguous int64 arrays: fast to reduce)."""
    keys = np.asarray(keys, dtype=np.int64)
    mask = (1 << _BITS) - 1
    return tuple(((keys >> shift) & mask) - _OFFSET for shift in (2 * _BITS, _BITS, 0))


def voxel_keys(points: np.ndarray, voxel_size: float) -> np.ndarray:
    """Keys of floor(point / voxel_size): ``pack(voxel_coordinates(points, voxel_size))``."""
    return cell_keys(points, np.full(3, voxel_size, np.float64))


def cell_keys(points: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Keys of floor(point / edge) per axis (``edges``: 3 cell sizes), each point's coordinates
    in float64 as ``voxel_coordinates`` takes them; ValueError as ``pack`` raises it."""
    points = np.asarray(points)
    if points.dtype not in (np.float32, np.float64):
        points = points.astype(np.float64)
    keys, inside = _cell_keys(points.reshape(-1, 3), np.asarray(edges, np.float64))
    if not inside:
        raise ValueError(f"voxel coordinates beyond +-{_LIMIT} (the map is too large for the grid)")
    return keys


@kernel
def _cell_keys(points, edges):
    """(keys, whether every coordinate fits 21 bits): float64 division, floor, pack."""
    keys = np.empty(points.shape[0], np.int64)
    inside = True
    for i in range(points.shape[0]):
        key = 0
        for a in range(3):
            c = np.int64(np.floor(np.float64(points[i, a]) / edges[a]))
            if abs(c) > _LIMIT:
                inside = False
            key = (key << _BITS) | (c + _OFFSET)
        keys[i] = key
    return keys, inside


def neighbour_steps(radius: int, include_centre: bool = True) -> np.ndarray:
    """(n, 3) voxel steps of the (2r+1)^3 cube around a voxel, in ``neighbour_offsets``'
    order."""
    steps = range(-radius, radius + 1)
    cube = [d for d in itertools.product(steps, steps, steps) if include_centre or any(d)]
    return np.asarray(cube, dtype=np.int64).reshape(-1, 3)


def neighbour_offsets(radius: int, include_centre: bool = True) -> np.ndarray:
    """Key offsets of the (2r+1)^3 cube of voxels around a voxel."""
    d = neighbour_steps(radius, include_centre)
    return (d[:, 0] << (2 * _BITS)) + (d[:, 1] << _BITS) + d[:, 2]
