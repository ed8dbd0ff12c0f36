"""Registration that is checked, and reseeded where the motion prior cannot hold.

KISS-ICP starts every registration from the constant-velocity prediction. At the second scan
there is no velocity yet (the prediction is "no motion"), so a first step of several metres, as
between low-rate keyframes taken at speed, lies beyond ICP's reach: it settles near zero on the
road, the velocity stays near zero, and the trajectory never starts (a 1 Hz street drive at
10 m/s: 17 m rmse, every scan reported ok). Here each scan's result is scored by the share of
its points that land within half a voxel of the previous scan (its *fit*); the first step, and
any scan whose fit falls far below the drive's usual one, is registered again from seeds
(steps along either horizontal axis, turns), and the best-fitting result is kept. A sensor
swept to and fro (hand-held, 10-45 degrees between keyframes) breaks the prediction the other
way: when the turn reverses, the prediction is off by twice the turn. So the seeds also start
from the previous pose (no motion) and from it turned by up to ``HOLD_TURNS``.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

# Seeds in the predicted pose's frame: steps along x and along y (metres; sensors differ in
# which axis looks ahead: KITTI's x, nuScenes' y), turns about z (degrees).
SEED_STEPS = (-10.0, -5.0, -2.5, 2.5, 5.0, 7.5, 10.0, 13.0, 16.0)
SEED_TURNS = (-45.0, -30.0, -15.0, 15.0, 30.0, 45.0)
# Seeds from the previous pose: no motion, and turns about z (degrees) wide enough for a
# reversed sweep.
HOLD_TURNS = (-90.0, -60.0, -40.0, -20.0, 20.0, 40.0, 60.0, 90.0)
# A seed's result is taken only if it fits this much better (share of points) than the prediction's.
SEED_MARGIN = 0.05
# Seeds are screened with a few ICP iterations each; the best few are registered in full.
SCREEN_ITERATIONS = 10
SCREEN_KEEP = 3


def seed_offsets() -> list[np.ndarray]:
    """4x4 offsets, applied on the right of the predicted pose, of the prediction's seeds."""
    offsets = []
    for axis in (0, 1):
        for step in SEED_STEPS:
            offset = np.eye(4)
            offset[axis, 3] = step
            offsets.append(offset)
    return offsets + [_turn(turn) for turn in SEED_TURNS]


def _turn(degrees: float) -> np.ndarray:
    offset, angle = np.eye(4), np.radians(degrees)
    offset[:2, :2] = [[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]]
    return offset


def seed_guesses(previous: np.ndarray, prediction: np.ndarray) -> list[np.ndarray]:
    """Initial poses to register from when the prediction failed: the prediction moved by every
    ``seed_offsets``, then the previous pose unmoved and turned by every ``HOLD_TURNS``."""
    guesses = [prediction @ offset for offset in seed_offsets()]
    return guesses + [previous] + [previous @ _turn(turn) for turn in HOLD_TURNS]


class FitScorer:
    """The previous scan's points (world frame) and the fit of a scan at a candidate pose."""

    def __init__(self, radius: float):
        self.radius = radius
        self._tree: cKDTree | None = None

    @property
    def ready(self) -> bool:
        return self._tree is not None

    def remember(self, points: np.ndarray, pose: np.ndarray) -> None:
        self._tree = cKDTree(points @ pose[:3, :3].T + pose[:3, 3])

    def fit(self, points: np.ndarray, pose: np.ndarray) -> float:
        """Share of ``points`` (sensor frame) within ``radius`` of the previous scan at ``pose``."""
        if self._tree is None or len(points) == 0:
            return float("nan")
        world = points @ pose[:3, :3].T + pose[:3, 3]
        distance, _ = self._tree.query(world, distance_upper_bound=self.radius)
        return float(np.mean(np.isfinite(distance)))
