"""Per-scan transforms of a training :class:`~mambamos.training.window_augment.Window` that add motion,
surface inconsistency and sensor error (see ``mambamos.training.window_augment`` for why)."""

from __future__ import annotations

import numpy as np

from mambamos.labels import MOS_MOVABLE, MOS_MOVING, MOS_STATIC
from mambamos.training.window import GROUND_SEMANTICS, Window


def _structure(arrays, max_range: float, origin: np.ndarray) -> np.ndarray:
    """Static or at-rest points that are not ground, within ``max_range`` of ``origin``."""
    xyz, _, classes, semantic, _ = arrays
    near = np.linalg.norm(xyz - origin, axis=1) < max_range
    return np.isin(classes, (MOS_STATIC, MOS_MOVABLE)) & ~np.isin(semantic, GROUND_SEMANTICS) & near


def _random_box(rng: np.random.Generator, centre: np.ndarray, horizontal: tuple, vertical: tuple):
    half = np.array([rng.uniform(*horizontal), rng.uniform(*horizontal), rng.uniform(*vertical)])
    yaw = rng.uniform(-np.pi, np.pi)
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])

    reach = float(np.hypot(half[0], half[1]))
    centre32 = centre.astype(np.float32)

    def inside(xyz: np.ndarray) -> np.ndarray:
        # A cheap upright bounding box first; the rotated test only on what it keeps.
        offset = xyz - centre32
        near = np.flatnonzero(
            (np.abs(offset[:, 0]) <= reach)
            & (np.abs(offset[:, 1]) <= reach)
            & (np.abs(offset[:, 2]) <= half[2])
        )
        mask = np.zeros(len(xyz), bool)
        local = offset[near].astype(np.float64) @ rotation
        mask[near] = np.all(np.abs(local) <= half, axis=1)
        return mask

    return inside


def inject_motion(window: Window, rng: np.random.Generator, speed: tuple[float, float]) -> Window:
    """Move 1-3 random chunks of static structure between scans, labelled moving in every scan.

    A chunk is what a box around a random static point holds (a piece of hedge, wall, a parked
    car, a pole); in scan i it is displaced by -v * t_i, so the current scan still sees it where
    it stands and the older scans see it where it came from."""
    for _ in range(int(rng.integers(1, 4))):
        candidates = np.flatnonzero(_structure(window.scan(0), 45.0, window.origins[0]))
        if len(candidates) < 20:
            return window
        centre = window.points[0][rng.choice(candidates)].astype(np.float64)
        inside = _random_box(rng, centre, (0.2, 3.0), (0.2, 2.0))
        slow = rng.random() < 1 / 3
        magnitude = (
            rng.uniform(speed[0], min(2.0, speed[1]))
            if slow
            else rng.uniform(min(2.0, speed[1]), speed[1])
        )
        heading = rng.uniform(-np.pi, np.pi)
        velocity = magnitude * np.array([np.cos(heading), np.sin(heading), 0.0])
        turn_rate = rng.normal(0.0, 0.2)  # rad/s: some chunks turn as they go

        def move(
            i: int, arrays, inside=inside, velocity=velocity, turn_rate=turn_rate, centre=centre
        ):
            xyz, inten, classes, semantic, instance = arrays
            members = inside(xyz) & ~np.isin(semantic, GROUND_SEMANTICS) & (classes > 0)
            if not members.any():
                return arrays
            t = float(window.seconds[i])  # noqa: B023 - window.map calls move at once
            angle = -turn_rate * t
            c, s = np.cos(angle), np.sin(angle)
            rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
            moved = (xyz[members] - centre) @ rotation.T + centre - velocity * t
            xyz, classes = xyz.copy(), classes.copy()
            xyz[members] = moved.astype(np.float32)
            classes[members] = MOS_MOVING
            return xyz, inten, classes, semantic, instance

        if np.count_nonzero(inside(window.points[0])) >= 10:
            window = window.map(move)
    return window


def porous_regions(window: Window, rng: np.random.Generator) -> Window:
    """2-8 regions of static points whose returns are re-drawn along their rays in every scan,
    as leaves and glass return: a share passes deeper, a share is lost, fresh in every scan."""
    candidates = np.flatnonzero(_structure(window.scan(0), 50.0, window.origins[0]))
    if len(candidates) < 20:
        return window
    regions = []
    for _ in range(int(rng.integers(2, 9))):
        centre = window.points[0][rng.choice(candidates)].astype(np.float64)
        regions.append(
            (
                _random_box(rng, centre, (0.5, 4.0), (0.4, 2.5)),
                rng.uniform(0.2, 0.8),
                rng.uniform(0.2, 1.5),
                rng.uniform(0.0, 0.3),
            )
        )

    def redraw(i: int, arrays):
        xyz, inten, classes, semantic, instance = arrays
        xyz, keep = xyz.copy(), np.ones(len(xyz), bool)
        structure = _structure(arrays, 1e9, window.origins[i])
        for inside, pass_share, depth, drop_share in regions:
            members = np.flatnonzero(inside(xyz) & structure)
            deeper = members[rng.random(len(members)) < pass_share]
            rays = xyz[deeper] - window.origins[i]
            rays /= np.maximum(np.linalg.norm(rays, axis=1, keepdims=True), 1e-6)
            xyz[deeper] += (rays * rng.uniform(0.0, depth, (len(deeper), 1))).astype(np.float32)
            keep[members[rng.random(len(members)) < drop_share]] = False
        return xyz[keep], inten[keep], classes[keep], semantic[keep], instance[keep]

    return window.map(redraw)


def pose_noise(window: Window, rng: np.random.Generator, sigma: tuple[float, float]) -> Window:
    """Each older scan moved rigidly about its own origin by a small pose error."""
    metres, degrees = sigma

    def perturb(i: int, arrays):
        if i == 0:
            return arrays
        roll, pitch, yaw = np.deg2rad(rng.normal(0.0, degrees, 3) * np.array([0.3, 0.3, 1.0]))
        cr, sr, cp, sp, cy, sy = (
            np.cos(roll),
            np.sin(roll),
            np.cos(pitch),
            np.sin(pitch),
            np.cos(yaw),
            np.sin(yaw),
        )
        rotation = (
            np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
            @ np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
            @ np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
        )
        shift = rng.normal(0.0, metres, 3) * np.array([1.0, 1.0, 0.5])
        origin = window.origins[i]
        xyz = ((arrays[0] - origin) @ rotation.T + origin + shift).astype(np.float32)
        return (xyz, *arrays[1:])

    return window.map(perturb)


def sweep_distortion(window: Window, rng: np.random.Generator, period: float = 0.1) -> Window:
    """Raw sweeps: each point shifted by the sensor's motion between its column's time and the
    sweep's reference time (what an unrectified spinning LiDAR returns while driving)."""
    if len(window) < 2:
        return window
    phase, reference = rng.uniform(0, 2 * np.pi), rng.choice([0.0, 0.5, 1.0])
    origins, seconds = window.origins, window.seconds

    def distort(i: int, arrays):
        j = i - 1 if i > 0 else 1  # a neighbour in time gives the velocity
        gap = abs(float(seconds[i] - seconds[j]))
        if gap <= 0:
            return arrays
        step = (origins[i - 1] - origins[i]) if i > 0 else (origins[0] - origins[1])
        per_sweep = step * period / gap
        rays = arrays[0] - origins[i]
        fraction = ((np.arctan2(rays[:, 1], rays[:, 0]) + phase) % (2 * np.pi)) / (2 * np.pi)
        xyz = (arrays[0] - (fraction - reference)[:, None] * per_sweep).astype(np.float32)
        return (xyz, *arrays[1:])

    return window.map(distort)


def intensity_change(window: Window, rng: np.random.Generator) -> Window:
    """Another sensor's remission: scaled, shuffled within the scan, or absent (zero)."""
    mode, scale = rng.integers(3), rng.uniform(0.4, 1.6)

    def change(i: int, arrays):
        inten = arrays[1]
        if mode == 0:
            inten = np.clip(inten * scale, 0.0, 1.0)
        elif mode == 1:
            inten = rng.permutation(inten)
        else:
            inten = np.zeros_like(inten)
        return (arrays[0], inten.astype(np.float32), *arrays[2:])

    return window.map(change)


def height_change(window: Window, rng: np.random.Generator) -> Window:
    """The sensor mounted higher or lower: every z (and every origin) shifted together."""
    dz = np.float32(rng.uniform(-0.5, 0.7))
    shifted = window.map(lambda i, a: (a[0] + np.array([0, 0, dz], np.float32), *a[1:]))
    shifted.origins = window.origins + np.array([0.0, 0.0, dz])
    return shifted


def occlude_regions(window: Window, rng: np.random.Generator) -> Window:
    """1-4 regions of static structure seen by only some scans (occlusion, a narrow field of view):
    either the older scans lose their points there (the current scan sees it first) or the current
    scan does. Labels stay static, so novelty alone, without a displaced trail, is not motion."""
    candidates = np.flatnonzero(_structure(window.scan(0), 50.0, window.origins[0]))
    if len(candidates) < 20 or len(window) < 2:
        return window
    regions = []
    for _ in range(int(rng.integers(1, 5))):
        centre = window.points[0][rng.choice(candidates)].astype(np.float64)
        hide_current = rng.random() < 0.3
        hidden = (
            {0}
            if hide_current
            else set(np.flatnonzero(rng.random(len(window) - 1) < rng.uniform(0.5, 1.0)) + 1)
        )
        regions.append((_random_box(rng, centre, (0.3, 3.0), (0.3, 2.0)), hidden))

    def hide(i: int, arrays):
        keep = np.ones(len(arrays[0]), bool)
        structure = _structure(arrays, 1e9, window.origins[i])
        for inside, hidden in regions:
            if i in hidden:
                keep &= ~(inside(arrays[0]) & structure)
        return tuple(a[keep] for a in arrays)

    return window.map(hide)
