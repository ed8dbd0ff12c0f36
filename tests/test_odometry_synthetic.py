"""A tiny synthetic street world for the odometry / loop-closure / pose-graph tests.

Not a ray-caster: the scene is a cloud of surface samples (ground with relief, building
facades on both sides of a rectangular block, poles and boxes at seeded random places), and a
scan is the samples within range of the sensor, subsampled, put in the sensor frame, with noise.
That is enough structure for ICP and for BEV place recognition, and it runs in milliseconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from staticmap.scan import Scan


def _yaw_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    pose = np.eye(4)
    c, s = np.cos(yaw), np.sin(yaw)
    pose[:3, :3] = [[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]
    pose[:3, 3] = [x, y, z]
    return pose


def ground_height(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    return 0.3 * np.sin(x / 9.0) + 0.2 * np.cos(y / 7.0)


def loop_trajectory(
    width: float = 80.0,
    height: float = 50.0,
    step: float = 2.0,
    laps: float = 1.1,
    corner: float = 8.0,
) -> np.ndarray:
    """Poses (N,4,4) driving a rounded rectangle centred on the origin, counter-clockwise."""
    hx, hy = width / 2 - corner, height / 2 - corner
    dense = []
    centres = [(hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy)]
    for k, (cx, cy) in enumerate(centres):
        phi = np.linspace(-np.pi / 2 + k * np.pi / 2, k * np.pi / 2, 60)
        dense.append(np.c_[cx + corner * np.cos(phi), cy + corner * np.sin(phi)])
    dense = np.concatenate(dense + [dense[0][:1]])
    seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    arc = np.r_[0.0, np.cumsum(seg)]
    lap = arc[-1]
    s_values = np.arange(0.0, laps * lap, step) % lap
    xy = np.c_[np.interp(s_values, arc, dense[:, 0]), np.interp(s_values, arc, dense[:, 1])]
    ahead = (s_values + 0.5) % lap
    xy_ahead = np.c_[np.interp(ahead, arc, dense[:, 0]), np.interp(ahead, arc, dense[:, 1])]
    yaw = np.arctan2(xy_ahead[:, 1] - xy[:, 1], xy_ahead[:, 0] - xy[:, 0])
    z = ground_height(xy[:, 0], xy[:, 1]) + 1.8
    return np.stack([_yaw_pose(x, y, h, a) for (x, y), h, a in zip(xy, z, yaw)])


def street_scene(
    width: float = 80.0,
    height: float = 50.0,
    seed: int = 0,
    spacing: float = 0.35,
    repeat_every: float | None = None,
) -> np.ndarray:
    """World-frame surface samples of a block circuit: ground, facades, poles, boxes.

    ``repeat_every`` makes the clutter along the streets periodic (two places look alike).
    """
    rng = np.random.default_rng(seed)
    extent_x, extent_y = width / 2 + 18, height / 2 + 18
    gx, gy = np.meshgrid(
        np.arange(-extent_x, extent_x, 2 * spacing), np.arange(-extent_y, extent_y, 2 * spacing)
    )
    gx, gy = gx.ravel(), gy.ravel()
    parts = [np.c_[gx, gy, ground_height(gx, gy)]]
    # Facades: inner block (offset -7 m from the road centre line) and outer blocks (+7 m).
    for offset in (-7.0, 7.0):
        hx, hy = width / 2 + offset, height / 2 + offset
        perimeter = np.arange(0.0, 4 * (hx + hy), spacing)
        walls = []
        for t in perimeter:
            if t < 2 * hx:
                walls.append((-hx + t, -hy))
            elif t < 2 * hx + 2 * hy:
                walls.append((hx, -hy + t - 2 * hx))
            elif t < 4 * hx + 2 * hy:
                walls.append((hx - (t - 2 * hx - 2 * hy), hy))
            else:
                walls.append((-hx, hy - (t - 4 * hx - 2 * hy)))
        walls = np.asarray(walls)
        heights = np.arange(0.0, 9.0, spacing)
        wx = np.repeat(walls[:, 0], len(heights))
        wy = np.repeat(walls[:, 1], len(heights))
        wz = np.tile(heights, len(walls)) + ground_height(wx, wy)
        keep = rng.random(len(wx)) < 0.5
        parts.append(np.c_[wx, wy, wz][keep])
    # Clutter: poles and boxes beside the road, seeded (or periodic along x).
    count = 70
    along = rng.uniform(-1, 1, count)
    side = rng.choice([-4.5, 4.5], count)
    for a, sd, size in zip(along, side, rng.uniform(0.3, 2.5, count)):
        if repeat_every is not None:
            a = (a * width / 2) % repeat_every / (width / 2)
        edge = rng.integers(4)
        if edge % 2 == 0:
            cx, cy = a * width / 2, (1 if edge == 0 else -1) * height / 2 + sd
        else:
            cx, cy = (1 if edge == 1 else -1) * width / 2 + sd, a * height / 2
        parts.append(_box(cx, cy, size, rng.uniform(1.0, 4.0), spacing))
    return np.concatenate(parts).astype(np.float64)


def _box(cx: float, cy: float, size: float, tall: float, spacing: float) -> np.ndarray:
    u = np.arange(-size / 2, size / 2 + 1e-9, spacing / 2)
    z = np.arange(0.0, tall, spacing / 2)
    faces = []
    for sign in (-1, 1):
        uu, zz = np.meshgrid(u, z)
        faces.append(np.c_[cx + sign * size / 2 + 0 * uu.ravel(), cy + uu.ravel(), zz.ravel()])
        faces.append(np.c_[cx + uu.ravel(), cy + sign * size / 2 + 0 * uu.ravel(), zz.ravel()])
    box = np.concatenate(faces)
    box[:, 2] += ground_height(np.array([cx]), np.array([cy]))[0]
    return box


def render_scan(
    scene: np.ndarray,
    pose: np.ndarray,
    rng: np.random.Generator,
    max_range: float = 40.0,
    points: int = 12000,
    noise: float = 0.02,
) -> np.ndarray:
    """Scene samples within ``max_range`` of the sensor, in the sensor frame, subsampled."""
    local = (scene - pose[:3, 3]) @ pose[:3, :3]
    near = local[np.linalg.norm(local, axis=1) < max_range]
    pick = rng.choice(len(near), size=min(points, len(near)), replace=False)
    return near[pick] + rng.normal(0.0, noise, (len(pick), 3))


@dataclass
class SyntheticSequence:
    """An in-memory Sequence of synthetic scans with ground-truth poses (10 Hz)."""

    poses: np.ndarray
    scene: np.ndarray
    seed: int = 0
    points: int = 12000
    format: str = "synthetic"
    path: Path = field(default_factory=lambda: Path("synthetic"))

    def __len__(self) -> int:
        return len(self.poses)

    def __getitem__(self, index: int) -> Scan:
        if not 0 <= index < len(self):
            raise IndexError(index)
        rng = np.random.default_rng((self.seed, index))
        pts = render_scan(self.scene, self.poses[index], rng, points=self.points)
        return Scan(points=pts, index=index, timestamp=0.1 * index, pose=self.poses[index])

    def __iter__(self):
        return (self[i] for i in range(len(self)))

    @property
    def has_labels(self) -> bool:
        return False


def make_loop_sequence(
    laps: float = 1.1, step: float = 2.0, seed: int = 0, points: int = 12000
) -> SyntheticSequence:
    return SyntheticSequence(
        loop_trajectory(step=step, laps=laps), street_scene(seed=seed), seed=seed, points=points
    )


def test_loop_trajectory_closes_and_scans_are_in_range():
    poses = loop_trajectory(laps=1.0, step=2.0)
    steps = np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1)
    assert np.allclose(steps, 2.0, atol=0.2)
    assert np.linalg.norm(poses[-1, :2, 3] - poses[0, :2, 3]) < 3.0
    seq = make_loop_sequence(laps=0.1, points=2000)
    scan = seq[1]
    assert len(scan) == 2000 and np.linalg.norm(scan.points, axis=1).max() < 41
