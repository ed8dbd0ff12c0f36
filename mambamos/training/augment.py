"""The official MambaMOS training augmentations, on the merged multi-scan cloud (numpy).

In the order of the official config: ``random_rotate_z`` (full turn, p=0.5), ``random_scale``
(isotropic, 0.9-1.1), ``random_flip`` (x and y each with p=0.5), ``random_jitter`` (sigma 0.005,
clip 0.02); after grid sampling, ``sphere_crop`` keeps the voxels nearest to a random voxel.
Every function returns a new array and draws from the given ``numpy.random.Generator``.
"""

from __future__ import annotations

import numpy as np


def random_rotate_z(xyz: np.ndarray, rng: np.random.Generator, p: float = 0.5) -> np.ndarray:
    """Rotate about z (through the current sensor origin) by U(-pi, pi), with probability p."""
    if rng.random() >= p:
        return xyz.copy()
    angle = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]], dtype=np.float32)
    return xyz @ rotation.T


def random_scale(
    xyz: np.ndarray, rng: np.random.Generator, low: float = 0.9, high: float = 1.1
) -> np.ndarray:
    return xyz * np.float32(rng.uniform(low, high))


def random_flip(xyz: np.ndarray, rng: np.random.Generator, p: float = 0.5) -> np.ndarray:
    """Negate x with probability p and, independently, y with probability p."""
    out = xyz.copy()
    for axis in (0, 1):
        if rng.random() < p:
            out[:, axis] = -out[:, axis]
    return out


def random_jitter(
    xyz: np.ndarray, rng: np.random.Generator, sigma: float = 0.005, clip: float = 0.02
) -> np.ndarray:
    noise = np.clip(rng.normal(0.0, sigma, size=xyz.shape), -clip, clip).astype(np.float32)
    return xyz + noise


def augment_points(xyz: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """The four geometric augmentations in the official order."""
    xyz = np.asarray(xyz, dtype=np.float32)
    for step in (random_rotate_z, random_scale, random_flip, random_jitter):
        xyz = step(xyz, rng)
    return xyz.astype(np.float32)


def sphere_crop(
    xyz: np.ndarray,
    rng: np.random.Generator,
    sample_rate: float = 0.8,
    max_points: int | None = None,
) -> np.ndarray:
    """Indices of the points kept by a random sphere crop: the ``sample_rate`` share (and at
    most ``max_points``) of points nearest to a randomly chosen point, in input order."""
    n = len(xyz)
    keep = int(np.ceil(n * sample_rate))
    if max_points is not None:
        keep = min(keep, int(max_points))
    if keep >= n:
        return np.arange(n)
    center = xyz[rng.integers(n)]
    distance = np.einsum("ij,ij->i", xyz - center, xyz - center)
    return np.sort(np.argpartition(distance, keep - 1)[:keep])
