"""Voxel keys: three signed 21-bit voxel coordinates packed into one int64.

Packing is linear per axis, so the key of a neighbour is the key plus a constant offset.
"""

from __future__ import annotations

import itertools

import numpy as np

_BITS = 21
_OFFSET = 1 << (_BITS - 1)
_LIMIT = _OFFSET - 1
COORDINATE_LIMIT = _LIMIT  # the largest |voxel coordinate| a key holds
AXIS_STEPS = (1 << (2 * _BITS), 1 << _BITS, 1)  # key change of one voxel along x, y, z
X_SHIFT = 2 * _BITS  # key >> X_SHIFT: the packed x field (x + offset), monotone in the key


# Voxel coordinates as three integer arrays (i, j, k), one entry per voxel.
Axes = tuple[np.ndarray, np.ndarray, np.ndarray]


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
    return pack(voxel_coordinates(points, voxel_size))


def neighbour_offsets(radius: int, include_centre: bool = True) -> np.ndarray:
    """Key offsets of the (2r+1)^3 cube of voxels around a voxel."""
    steps = range(-radius, radius + 1)
    cube = [d for d in itertools.product(steps, steps, steps) if include_centre or any(d)]
    d = np.asarray(cube, dtype=np.int64).reshape(-1, 3)
    return (d[:, 0] << (2 * _BITS)) + (d[:, 1] << _BITS) + d[:, 2]
