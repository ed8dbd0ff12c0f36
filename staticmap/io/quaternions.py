"""Rotation matrices and unit quaternions (x, y, z, w), in numpy.

The build writes its TUM poses at the end of the odometry; importing ``scipy.spatial`` for the
conversion cost 0.25-0.5 CPU s of the build's own core there. The matrix-to-quaternion rule
is the one ``scipy.spatial.transform.Rotation.from_matrix`` uses (the largest of the trace
and the diagonal picks the stable formula, then normalised), so the files are the same.
"""

from __future__ import annotations

import numpy as np


def matrix_to_quaternion(rotations: np.ndarray) -> np.ndarray:
    """(..., 3, 3) rotation matrices -> (..., 4) unit quaternions (x, y, z, w)."""
    m = np.asarray(rotations, dtype=np.float64)
    shape = m.shape[:-2]
    m = m.reshape(-1, 3, 3)
    diagonal = np.einsum("nii->ni", m)
    trace = diagonal.sum(axis=1)
    choice = np.argmax(np.c_[diagonal, trace], axis=1)
    q = np.empty((len(m), 4))
    rows = np.flatnonzero(choice == 3)  # the trace is largest: w is the well-conditioned one
    q[rows, 0] = m[rows, 2, 1] - m[rows, 1, 2]
    q[rows, 1] = m[rows, 0, 2] - m[rows, 2, 0]
    q[rows, 2] = m[rows, 1, 0] - m[rows, 0, 1]
    q[rows, 3] = 1 + trace[rows]
    for i in range(3):  # diagonal element i is largest: component i is
        rows = np.flatnonzero(choice == i)
        j, k = (i + 1) % 3, (i + 2) % 3
        q[rows, i] = 1 - trace[rows] + 2 * m[rows, i, i]
        q[rows, j] = m[rows, j, i] + m[rows, i, j]
        q[rows, k] = m[rows, k, i] + m[rows, i, k]
        q[rows, 3] = m[rows, k, j] - m[rows, j, k]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    return q.reshape(*shape, 4)


def quaternion_to_matrix(quaternions: np.ndarray) -> np.ndarray:
    """(..., 4) quaternions (x, y, z, w), normalised here -> (..., 3, 3) rotation matrices."""
    q = np.asarray(quaternions, dtype=np.float64)
    shape = q.shape[:-1]
    q = q.reshape(-1, 4)
    norm = np.linalg.norm(q, axis=1)
    if not np.all(norm > 0):
        raise ValueError("a quaternion of norm 0 is no rotation")
    x, y, z, w = (q / norm[:, None]).T
    m = np.empty((len(q), 3, 3))
    m[:, 0, 0] = 1 - 2 * (y * y + z * z)
    m[:, 0, 1] = 2 * (x * y - z * w)
    m[:, 0, 2] = 2 * (x * z + y * w)
    m[:, 1, 0] = 2 * (x * y + z * w)
    m[:, 1, 1] = 1 - 2 * (x * x + z * z)
    m[:, 1, 2] = 2 * (y * z - x * w)
    m[:, 2, 0] = 2 * (x * z - y * w)
    m[:, 2, 1] = 2 * (y * z + x * w)
    m[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return m.reshape(*shape, 3, 3)
