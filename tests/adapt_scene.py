"""A small ray-cast street for the self-adaptation tests: ground, two facades, a parked box and
two cars driving past a moving sensor, with exact SemanticKITTI labels (fast and deterministic)."""

from __future__ import annotations

import numpy as np

from staticmap.scan import Scan

GROUND, FACADE, PARKED, MOVING = 40, 50, 10, 252


def _box_hits(
    origin: np.ndarray, directions: np.ndarray, low: np.ndarray, high: np.ndarray
) -> np.ndarray:
    """Ray parameter of the first hit of an axis-aligned box (inf where missed)."""
    with np.errstate(divide="ignore", invalid="ignore"):
        a, b = (low - origin) / directions, (high - origin) / directions
    near = np.nanmax(np.minimum(a, b), axis=1)
    far = np.nanmin(np.maximum(a, b), axis=1)
    return np.where((far >= np.maximum(near, 0.0)) & (near > 0), near, np.inf)


def street_scans(frames: int = 20, beams: int = 32, columns: int = 720) -> list[Scan]:
    elevation = np.radians(np.linspace(-24.0, 4.0, beams))
    azimuth = np.linspace(-np.pi, np.pi, columns, endpoint=False)
    el, az = np.meshgrid(elevation, azimuth, indexing="ij")
    directions = np.column_stack(
        [(np.cos(el) * np.cos(az)).ravel(), (np.cos(el) * np.sin(az)).ravel(), np.sin(el).ravel()]
    )
    scans = []
    for k in range(frames):
        origin = np.array([0.5 * k, 0.0, 0.0])
        cars = {
            "parked": (np.array([9.0, -7.0, -1.7]), np.array([13.0, -5.2, -0.2]), PARKED),
            "east": (
                np.array([-4.0 + 0.9 * k, 3.0, -1.7]),
                np.array([0.5 + 0.9 * k, 4.8, -0.2]),
                MOVING,
            ),
            "west": (
                np.array([20.0 - 1.0 * k, -4.0, -1.7]),
                np.array([24.5 - 1.0 * k, -2.2, -0.2]),
                MOVING,
            ),
        }
        with np.errstate(divide="ignore"):
            candidates = [
                np.where(directions[:, 2] < 0, (-1.7 - origin[2]) / directions[:, 2], np.inf),
                np.where(directions[:, 1] > 0, (12.0 - origin[1]) / directions[:, 1], np.inf),
                np.where(directions[:, 1] < 0, (-12.0 - origin[1]) / directions[:, 1], np.inf),
            ]
        ids = [GROUND, FACADE, FACADE]
        for low, high, label in cars.values():
            candidates.append(_box_hits(origin, directions, low, high))
            ids.append(label)
        t = np.stack(candidates, axis=1)
        first = np.argmin(t, axis=1)
        reach = t[np.arange(len(t)), first]
        hit = reach < 60.0
        points = directions[hit] * reach[hit, None]
        pose = np.eye(4)
        pose[:3, 3] = origin
        scans.append(
            Scan(
                points=points.astype(np.float32),
                index=k,
                timestamp=0.1 * k,
                intensity=np.full(int(hit.sum()), 0.5, np.float32),
                labels=np.asarray(ids, np.uint32)[first[hit]],
                pose=pose,
            )
        )
    return scans
