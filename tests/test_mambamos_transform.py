"""The compiled rigid transform gives numpy's ``(points @ R.T + t).astype(float32)`` bit for bit."""

from __future__ import annotations

import numpy as np
import pytest

from mambamos.data import scans_to_current_frame
from mambamos.ops.transform import transform_points
from staticmap.scan import Scan


def pose(seed: int, scale: float = 30.0) -> np.ndarray:
    """A sensor-to-world pose: a rotation about a tilted axis and a translation of ~``scale`` m."""
    rng = np.random.default_rng(seed)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    angle = rng.uniform(-np.pi, np.pi)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    out = np.eye(4)
    out[:3, :3] = np.eye(3) + np.sin(angle) * k + (1 - np.cos(angle)) * k @ k
    out[:3, 3] = rng.normal(scale=scale, size=3)
    return out


def cloud(n: int, seed: int) -> np.ndarray:
    """LiDAR-like float32 points (ranges 1-80 m, a ground plane), exact zeros among them."""
    rng = np.random.default_rng(seed)
    angle = rng.uniform(0, 2 * np.pi, n)
    ranges = 1 + 79 * rng.uniform(size=n) ** 2
    points = np.stack(
        [
            ranges * np.cos(angle),
            ranges * np.sin(angle),
            np.where(rng.uniform(size=n) < 0.5, -1.73, rng.normal(size=n)),
        ],
        1,
    )
    points[:50] = 0.0
    points[50:100, 1] = -0.0
    return points.astype(np.float32)


def reference(points: np.ndarray, transform: np.ndarray, dtype=np.float32) -> np.ndarray:
    return (points @ transform[:3, :3].T + transform[:3, 3]).astype(dtype)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("seed", range(4))
def test_transform_equals_numpy_bit_for_bit(seed, dtype):
    points = cloud(50_000, seed)
    relative = np.linalg.inv(pose(seed)) @ pose(seed + 100)
    for transform in (relative, np.eye(4), np.linalg.inv(pose(seed)) @ pose(seed)):
        got = transform_points(points, transform, dtype)
        assert got.dtype == dtype
        # The float64 sums themselves (dtype float64) must agree, not only their float32 rounding.
        assert np.array_equal(
            got.view(np.uint8), reference(points, transform, dtype).view(np.uint8)
        )


def test_transform_float64_points_and_fallback():
    points = cloud(10_000, 7).astype(np.float64)[::2]  # not contiguous
    transform = np.linalg.inv(pose(1)) @ pose(2)
    assert np.array_equal(transform_points(points, transform), reference(points, transform))
    ints = np.arange(30).reshape(10, 3)  # any other dtype takes numpy's expression
    assert np.array_equal(transform_points(ints, transform), reference(ints, transform))
    assert transform_points(np.zeros((0, 3), np.float32), transform).shape == (0, 3)


def test_scans_to_current_frame_equals_the_numpy_expression():
    scans = [Scan(points=cloud(20_000, i), index=i) for i in range(3)]
    poses = [pose(10 + i, scale=5.0) for i in range(3)]
    got = scans_to_current_frame(scans, poses)
    to_current = np.linalg.inv(poses[0])
    for scan, p, points in zip(scans, poses, got):
        assert np.array_equal(
            points.view(np.uint32), reference(scan.points, to_current @ p).view(np.uint32)
        )


def test_transform_on_the_real_kitti360_scans():
    from real_data import require_kitti360

    files = sorted(require_kitti360().glob("*.bin"))[:8]
    transform = np.linalg.inv(pose(3, scale=8.0)) @ pose(4, scale=8.0)
    for path in files:
        points = np.fromfile(path, dtype=np.float32).reshape(-1, 4)[:, :3]
        for dtype in (np.float32, np.float64):
            got = transform_points(points, transform, dtype)
            assert np.array_equal(
                got.view(np.uint8), reference(points, transform, dtype).view(np.uint8)
            )
