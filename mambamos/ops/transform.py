"""Rigid transforms of point clouds in one compiled loop, with numpy's (BLAS's) float64 arithmetic.

``mambamos.data.scans_to_current_frame`` put every scan of a window into the current frame as
``(points @ R.T + t).astype(float32)``: numpy casts the float32 points to float64 in buffered
chunks, calls BLAS's ``dgemm`` on each, adds ``t`` in a second (N, 3) float64 array and casts
again. That was 0.023 CPU s a KITTI-360 window on one BLAS thread, and 0.1-0.25 s where OpenBLAS
runs its default threads (``staticmap build`` without ``OPENBLAS_NUM_THREADS``), which spin on
the core the build needs after each call. Here one pass reads a point and writes its float32
result, on the calling thread only.

The result is the same bit for bit: OpenBLAS's ``dgemm`` kernels start each accumulator at zero
and add the K = 3 products in order with fused multiply-adds (``acc = fma(a_k, b_k, acc)``), and
numpy then adds ``t`` and rounds to float32; this loop does exactly that, with LLVM's ``fma``
(``tests/test_mambamos_transform.py`` checks it against the numpy expression). On a CPU where
BLAS takes a kernel without FMA the two could differ in the last float64 bit.
"""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel
from mambamos.ops.fma import fma


@kernel
def _transform_into(points, rotation, shift, out):
    """out[i] = R @ points[i] + t in out's dtype: per row, fma over the 3 products from zero, + t."""
    for i in range(points.shape[0]):
        x = np.float64(points[i, 0])
        y = np.float64(points[i, 1])
        z = np.float64(points[i, 2])
        for a in range(3):
            acc = fma(z, rotation[a, 2], fma(y, rotation[a, 1], fma(x, rotation[a, 0], 0.0)))
            out[i, a] = acc + shift[a]


def transform_points(points: np.ndarray, transform: np.ndarray, dtype=np.float32) -> np.ndarray:
    """``(points @ transform[:3, :3].T + transform[:3, 3]).astype(dtype)`` bit for bit, for
    (N, 3) float32 or float64 ``points``, a 4x4 ``transform`` (taken as float64) and ``dtype``
    float32 or float64 (the sum before its rounding: what the tests compare)."""
    points = np.asarray(points)
    transform = np.asarray(transform, dtype=np.float64)
    if (
        points.dtype not in (np.float32, np.float64)
        or points.ndim != 2
        or points.shape[1] != 3
        or np.dtype(dtype) not in (np.float32, np.float64)
    ):
        return (points @ transform[:3, :3].T + transform[:3, 3]).astype(dtype)
    out = np.empty(points.shape, dtype=dtype)
    _transform_into(
        np.ascontiguousarray(points),
        np.ascontiguousarray(transform[:3, :3]),
        np.ascontiguousarray(transform[:3, 3]),
        out,
    )
    return out
