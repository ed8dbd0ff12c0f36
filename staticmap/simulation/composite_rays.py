"""One real scan with object meshes ray-cast into it (all in the sensor frame).

Every real point's ray is cast against the objects: where an object surface is nearer than the
real return, the point moves onto the object and takes its label (the real point behind is
shadowed: it is simply not in this scan). Rays that returned nothing (empty cells of the scan's
own beam-by-azimuth grid) are cast too, and get a point where they hit an object. Inserted points
get range noise and dropout, and an intensity drawn from the scan's own distribution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REAL, ON_OBJECT, NEW = 0, 1, 2  # where each output point comes from
MARGIN = 0.1  # metres an object surface must be in front of a real return to take its ray


@dataclass
class Composited:
    points: np.ndarray  # (N, 3) float32, sensor frame
    intensity: np.ndarray  # (N,) float32
    labels: np.ndarray  # (N,) uint32
    source: np.ndarray  # (N,) uint8: REAL, ON_OBJECT or NEW
    shadowed: int  # real points hidden behind an object


def missing_rays(points: np.ndarray, beams: int, columns: int, min_fill: float = 0.3) -> np.ndarray:
    """Unit directions of the rays the scan's sensor sent that returned nothing.

    The scan's points are binned by elevation (``beams`` equal bins over the scan's span) and
    azimuth (``columns`` bins); a row counts as a beam when at least ``min_fill`` of its columns
    hold a point, so that bins between the real beams of a non-uniform sensor add nothing. An
    empty cell of such a row is a ray with no return, at the row's median elevation.
    """
    r = np.linalg.norm(points, axis=1)
    valid = r > 1e-6
    if valid.sum() < 10:
        return np.zeros((0, 3))
    elevation = np.arcsin(np.clip(points[valid, 2] / r[valid], -1, 1))
    azimuth = np.arctan2(points[valid, 1], points[valid, 0])
    low, high = elevation.min(), elevation.max()
    row = np.clip(
        ((elevation - low) / max(high - low, 1e-9) * beams).astype(np.int64), 0, beams - 1
    )
    col = np.clip(((azimuth + np.pi) / (2 * np.pi) * columns).astype(np.int64), 0, columns - 1)
    filled = np.zeros((beams, columns), bool)
    filled[row, col] = True
    rows = np.flatnonzero(filled.mean(axis=1) >= min_fill)
    if not len(rows):
        return np.zeros((0, 3))
    row_elevation = np.array([np.median(elevation[row == b]) for b in rows])
    empty_row, empty_col = np.nonzero(~filled[rows])
    el = row_elevation[empty_row]
    az = (empty_col + 0.5) / columns * 2 * np.pi - np.pi
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], 1)


def _cast(mesh: tuple, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(range, triangle, normal) of each ray from the origin against the mesh (inf: miss)."""
    import open3d as o3d

    vertices, triangles = mesh[0], mesh[1]
    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(vertices, np.float32)),
        o3d.core.Tensor(np.asarray(triangles, np.uint32)),
    )
    rays = np.concatenate([np.zeros_like(directions), directions], 1).astype(np.float32)
    hit = scene.cast_rays(o3d.core.Tensor(rays))
    return (
        hit["t_hit"].numpy().astype(np.float64),
        hit["primitive_ids"].numpy().astype(np.int64),
        hit["primitive_normals"].numpy(),
    )


def _intensity(
    reflectivity: np.ndarray,
    normals: np.ndarray,
    directions: np.ndarray,
    reference: np.ndarray,
    rng: np.random.Generator,
) -> np.ndarray:
    """Reflectivity and incidence as a level in [0, 1], read off the scan's own intensities."""
    cosine = np.abs(np.einsum("ij,ij->i", normals, directions))
    level = np.clip(
        reflectivity * (0.35 + 0.65 * np.sqrt(cosine)) + rng.normal(0, 0.05, len(cosine)), 0, 1
    )
    if not len(reference):
        return level.astype(np.float32)
    return np.quantile(reference, level).astype(np.float32)


def composite_scan(
    points: np.ndarray,
    intensity: np.ndarray,
    labels: np.ndarray,
    mesh: tuple,
    rng: np.random.Generator,
    no_return: np.ndarray | None = None,
    range_noise: float = 0.02,
    dropout: float = 0.0,
    max_range: float = 120.0,
) -> Composited:
    """Ray-cast ``mesh`` (vertices, triangles, per-triangle label, reflectivity; sensor frame) into a scan.

    ``no_return``: unit directions of rays that returned nothing (``missing_rays``), or None.
    """
    points = np.asarray(points, np.float64).reshape(-1, 3)
    intensity = np.asarray(intensity, np.float32).reshape(-1)
    labels = np.asarray(labels, np.uint32).reshape(-1)
    source = np.zeros(len(points), np.uint8)
    if not len(mesh[1]):
        return Composited(points.astype(np.float32), intensity, labels, source, 0)
    tri_labels, tri_reflectivity = np.asarray(mesh[2]), np.asarray(mesh[3])
    r = np.linalg.norm(points, axis=1)
    directions = points / np.maximum(r, 1e-9)[:, None]
    t, triangle, normal = _cast(mesh, directions)
    taken = (t < r - MARGIN) & (r > 1e-6)
    noisy = t + rng.normal(0.0, range_noise, len(t))
    lost = taken & (rng.random(len(t)) < dropout)  # the object's return dropped: no point at all
    moved = taken & ~lost
    out_points, out_intensity, out_labels = points.copy(), intensity.copy(), labels.copy()
    out_points[moved] = directions[moved] * noisy[moved, None]
    out_labels[moved] = tri_labels[triangle[moved]]
    out_intensity[moved] = _intensity(
        tri_reflectivity[triangle[moved]], normal[moved], directions[moved], intensity, rng
    )
    source[moved] = ON_OBJECT
    keep = ~lost
    parts = [(out_points[keep], out_intensity[keep], out_labels[keep], source[keep])]
    if no_return is not None and len(no_return):
        t_new, tri_new, normal_new = _cast(mesh, no_return)
        hit = (t_new < max_range) & (rng.random(len(t_new)) >= dropout)
        ranges = t_new[hit] + rng.normal(0.0, range_noise, int(hit.sum()))
        parts.append(
            (
                no_return[hit] * ranges[:, None],
                _intensity(
                    tri_reflectivity[tri_new[hit]], normal_new[hit], no_return[hit], intensity, rng
                ),
                tri_labels[tri_new[hit]],
                np.full(int(hit.sum()), NEW, np.uint8),
            )
        )
    merged = [np.concatenate(column) for column in zip(*parts)]
    return Composited(
        merged[0].astype(np.float32),
        merged[1].astype(np.float32),
        merged[2].astype(np.uint32),
        merged[3],
        int(taken.sum()),
    )
