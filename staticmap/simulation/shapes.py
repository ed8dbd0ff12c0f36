"""Triangle meshes of simple solids as numpy arrays, and a container that merges them.

Merging every static object into one mesh with per-triangle attributes keeps the ray-casting
scene to two geometries and lets a hit's primitive id look up its label directly.
"""

from __future__ import annotations

import numpy as np

# Surface materials: how a ray that reaches a triangle behaves (staticmap.simulation.returns).
SOLID, VEGETATION, GLASS, THIN = 0, 1, 2, 3

_BOX_VERTICES = np.array(
    [[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 1.0)], dtype=np.float64
)
_BOX_TRIANGLES = np.array(
    [
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ],
    dtype=np.int64,
)


def box(length: float, width: float, height: float) -> tuple[np.ndarray, np.ndarray]:
    """Box centred on x/y, standing on z=0."""
    return _BOX_VERTICES * [length, width, height], _BOX_TRIANGLES


def cylinder(radius: float, height: float, sides: int = 8) -> tuple[np.ndarray, np.ndarray]:
    """Vertical prism standing on z=0."""
    angle = np.arange(sides) * 2 * np.pi / sides
    ring = np.stack([radius * np.cos(angle), radius * np.sin(angle)], 1)
    vertices = np.concatenate(
        [
            np.column_stack([ring, np.zeros(sides)]),
            np.column_stack([ring, np.full(sides, height)]),
            [[0, 0, 0], [0, 0, height]],
        ]
    )
    i = np.arange(sides)
    j = (i + 1) % sides
    sides_tri = np.concatenate(
        [np.stack([i, j, j + sides], 1), np.stack([i, j + sides, i + sides], 1)]
    )
    caps = np.concatenate(
        [
            np.stack([np.full(sides, 2 * sides), j, i], 1),
            np.stack([np.full(sides, 2 * sides + 1), i + sides, j + sides], 1),
        ]
    )
    return vertices, np.concatenate([sides_tri, caps])


def sphere(radius: float, rings: int = 6, segments: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """UV sphere centred on the origin."""
    theta = np.linspace(0, np.pi, rings + 1)[1:-1]
    phi = np.arange(segments) * 2 * np.pi / segments
    t, p = np.meshgrid(theta, phi, indexing="ij")
    body = np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], -1).reshape(-1, 3)
    vertices = np.concatenate([[[0, 0, 1]], body, [[0, 0, -1]]]) * radius
    top, bottom = 0, len(vertices) - 1
    triangles = []
    for s in range(segments):
        n = (s + 1) % segments
        triangles.append([top, 1 + s, 1 + n])
        triangles.append([bottom, 1 + (rings - 2) * segments + n, 1 + (rings - 2) * segments + s])
        for r in range(rings - 2):
            a, b = 1 + r * segments + s, 1 + r * segments + n
            c, d = a + segments, b + segments
            triangles += [[a, c, d], [a, d, b]]
    return vertices, np.array(triangles, dtype=np.int64)


def convex_blob(
    rng: np.random.Generator, size: np.ndarray, points: int = 14
) -> tuple[np.ndarray, np.ndarray]:
    """Convex hull of random points in an ellipsoid of extents ``size`` (x, y, z), standing on z=0."""
    from scipy.spatial import ConvexHull

    direction = rng.normal(size=(points, 3))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    cloud = direction * rng.uniform(0.6, 1.0, (points, 1)) * np.asarray(size) / 2
    hull = ConvexHull(cloud)
    used = np.unique(hull.simplices)
    remap = np.full(points, -1)
    remap[used] = np.arange(len(used))
    vertices = cloud[used] - [0.0, 0.0, cloud[used, 2].min()]
    return vertices, remap[hull.simplices].astype(np.int64)


def place(vertices: np.ndarray, yaw: float, position) -> np.ndarray:
    """Rotate about z by ``yaw`` and translate to ``position`` (x, y, z)."""
    c, s = np.cos(yaw), np.sin(yaw)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    return vertices @ rotation.T + np.asarray(position, dtype=np.float64)


class MeshBuilder:
    """Accumulates solids with a semantic id, an instance id and a reflectivity each."""

    def __init__(self) -> None:
        self._vertices: list[np.ndarray] = []
        self._triangles: list[np.ndarray] = []
        self._attributes: list[tuple[int, int, float, int]] = []
        self._materials: list[int] = []
        self._count = 0

    def add(
        self,
        vertices: np.ndarray,
        triangles: np.ndarray,
        semantic: int,
        instance: int = 0,
        reflectivity: float = 0.3,
        material: int = SOLID,
    ) -> int:
        """Add one solid; returns its index (for ``set_material``)."""
        self._vertices.append(vertices)
        self._triangles.append(triangles + self._count)
        self._attributes.append((semantic, instance, reflectivity, len(triangles)))
        self._materials.append(material)
        self._count += len(vertices)
        return len(self._attributes) - 1

    def set_material(self, solid: int, material: int) -> None:
        self._materials[solid] = material

    def surface(self) -> tuple[np.ndarray, np.ndarray]:
        """(per-triangle material uint8, per-triangle solid index int64), in ``build`` order."""
        counts = [a[3] for a in self._attributes]
        return (
            np.repeat(np.asarray(self._materials, np.uint8), counts),
            np.repeat(np.arange(len(counts)), counts),
        )

    def __len__(self) -> int:
        return len(self._attributes)

    def build(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(vertices float32, triangles uint32, per-triangle label uint32, reflectivity float32).

        Labels follow the SemanticKITTI encoding: semantic | instance << 16.
        """
        if not self._attributes:
            empty = np.zeros((0, 3))
            return (
                empty.astype(np.float32),
                empty.astype(np.uint32),
                np.zeros(0, np.uint32),
                np.zeros(0, np.float32),
            )
        counts = [a[3] for a in self._attributes]
        labels = np.repeat([a[0] | (a[1] << 16) for a in self._attributes], counts).astype(
            np.uint32
        )
        reflectivity = np.repeat([a[2] for a in self._attributes], counts).astype(np.float32)
        return (
            np.concatenate(self._vertices).astype(np.float32),
            np.concatenate(self._triangles).astype(np.uint32),
            labels,
            reflectivity,
        )
