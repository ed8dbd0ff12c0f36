"""Ground with relief: a gentle tilt, rolling hills, road bumps, a curb and raised sidewalks."""

from __future__ import annotations

import numpy as np

from staticmap.simulation import road as cross

CURB_HEIGHT = 0.15
VERGE_HEIGHT = 0.08


class Terrain:
    """Height field ``height(xy)`` built from seeded random waves; also meshes itself."""

    def __init__(self, loop: cross.RoadLoop, rng: np.random.Generator, relief: float = 1.0):
        self.loop = loop
        self.tilt = rng.uniform(-0.015, 0.015, size=2) * relief
        # (amplitude m, wavelength m) bands: hills, undulations, road bumps.
        bands = [(0.45, 40.0, 90.0), (0.15, 6.0, 14.0), (0.05, 1.5, 4.0)]
        waves = []
        for amplitude, shortest, longest in bands:
            for _ in range(3):
                direction = rng.uniform(0, 2 * np.pi)
                wavelength = rng.uniform(shortest, longest)
                k = 2 * np.pi / wavelength * np.array([np.cos(direction), np.sin(direction)])
                waves.append(
                    (amplitude * relief / 3 * rng.uniform(0.6, 1.4), k, rng.uniform(0, 2 * np.pi))
                )
        self.waves = waves
        # Rougher ground off the road (grass, soil): short bumps that only the verge carries.
        self.rough = [
            (
                0.04 * relief * rng.uniform(0.6, 1.4),
                2 * np.pi / rng.uniform(1.0, 3.0) * np.array([np.cos(a), np.sin(a)]),
                rng.uniform(0, 2 * np.pi),
            )
            for a in rng.uniform(0, 2 * np.pi, size=4)
        ]

    def relief(self, xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=np.float64)
        z = xy @ self.tilt
        for amplitude, k, phase in self.waves:
            z = z + amplitude * np.sin(xy @ k + phase)
        return z

    def step(self, offset: np.ndarray) -> np.ndarray:
        """Height added by the cross-section: curb and sidewalk, verge beyond (both sides)."""
        d = np.abs(offset)
        sidewalk = np.clip((d - cross.CURB) / 0.06, 0.0, 1.0) * CURB_HEIGHT
        verge = np.clip((d - cross.SIDEWALK_EDGE) / 0.5, 0.0, 1.0) * (VERGE_HEIGHT - CURB_HEIGHT)
        return sidewalk + verge

    def height(self, xy: np.ndarray) -> np.ndarray:
        xy = np.atleast_2d(xy)
        offset = self.loop.lateral_offset(xy)
        verge = np.clip((np.abs(offset) - cross.SIDEWALK_EDGE) / 1.0, 0.0, 1.0)
        rough = sum(a * np.sin(xy @ k + p) for a, k, p in self.rough)
        return self.relief(xy) + self.step(offset) + verge * rough

    def ground_label(self, xy: np.ndarray) -> np.ndarray:
        """SemanticKITTI ids of ground points: road 40, parking 44, sidewalk 48, terrain 72."""
        d = np.abs(self.loop.lateral_offset(np.atleast_2d(xy)))
        labels = np.full(len(d), 72, dtype=np.uint32)
        labels[d < cross.SIDEWALK_EDGE] = 48
        labels[d < cross.CURB] = 44
        labels[d < cross.ROAD_EDGE] = 40
        return labels

    def mesh(self, margin: float = 70.0, spacing: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
        """(vertices (V,3) float32, triangles (T,3) uint32) covering the loop plus ``margin``."""
        extent = np.abs(self.loop.points).max(axis=0) + margin
        xs = np.arange(-extent[0], extent[0] + spacing, spacing)
        ys = np.arange(-extent[1], extent[1] + spacing, spacing)
        grid_x, grid_y = np.meshgrid(xs, ys)
        xy = np.stack([grid_x.ravel(), grid_y.ravel()], 1)
        vertices = np.column_stack([xy, self.height(xy)]).astype(np.float32)
        index = np.arange(len(xy)).reshape(len(ys), len(xs))
        a, b = index[:-1, :-1].ravel(), index[:-1, 1:].ravel()
        c, d = index[1:, :-1].ravel(), index[1:, 1:].ravel()
        triangles = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
        return vertices, triangles.astype(np.uint32)
