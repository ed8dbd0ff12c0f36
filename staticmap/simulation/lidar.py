"""A spinning multi-beam LiDAR ray-cast with open3d's RaycastingScene.

Rays come column-major (column * beams + beam). A snapshot scan casts every ray from the pose
at the frame time (like KITTI's motion-compensated scans); a raw sweep (staticmap.simulation.sweep)
gives every ray its own origin. Returns get Gaussian range noise, random dropout and an
intensity from the surface reflectivity and the incidence angle.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from staticmap.simulation.config import SensorConfig
from staticmap.simulation.sensors import beam_elevations  # noqa: F401  (re-exported)

EPSILON = 0.01  # metres a recast ray starts beyond the surface it passes


def ray_directions(config: SensorConfig, phase: float) -> np.ndarray:
    """Unit directions (beams*columns, 3) in the sensor frame, column-major like a spin."""
    elevation = beam_elevations(config.beams, config.model)
    azimuth = phase + np.arange(config.columns) * 2 * np.pi / config.columns
    el, az = np.meshgrid(elevation, azimuth, indexing="xy")
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(
        -1, 3
    )


class RayCaster:
    """Casts a scan into one static scene and per-frame scenes of moving agents."""

    def __init__(
        self,
        ground: tuple[np.ndarray, np.ndarray],
        objects: tuple,
        surface: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> None:
        import open3d as o3d

        self._o3d = o3d
        self.static = o3d.t.geometry.RaycastingScene()
        self.ground_id = self.static.add_triangles(
            o3d.core.Tensor(ground[0]), o3d.core.Tensor(ground[1])
        )
        vertices, triangles, self.object_labels, self.object_reflectivity = objects
        self.objects_id = self.static.add_triangles(
            o3d.core.Tensor(vertices), o3d.core.Tensor(triangles)
        )
        count = len(self.object_labels)
        self.object_material, self.object_solid = (
            surface if surface is not None else (np.zeros(count, np.uint8), np.arange(count))
        )

    def _cast(self, scene, rays: np.ndarray) -> dict[str, np.ndarray]:
        result = scene.cast_rays(self._o3d.core.Tensor(rays))
        return {
            key: result[key].numpy()
            for key in ("t_hit", "geometry_ids", "primitive_ids", "primitive_normals")
        }

    def cast_static(self, rays: np.ndarray) -> dict[str, np.ndarray]:
        """Nearest static hit per ray (N, 6 float32): range, kind (0 miss, 1 ground, 2 object),
        label, reflectivity, normal and the object triangle (-1 for ground and misses)."""
        hit = self._cast(self.static, rays)
        t = hit["t_hit"].astype(np.float64)
        kind = np.where(hit["geometry_ids"] == self.ground_id, 1, 2)
        kind[~np.isfinite(t)] = 0
        primitive = hit["primitive_ids"].astype(np.int64)
        labels = np.zeros(len(t), np.uint32)
        reflectivity = np.zeros(len(t), np.float32)
        is_object = kind == 2
        labels[is_object] = self.object_labels[primitive[is_object]]
        reflectivity[is_object] = self.object_reflectivity[primitive[is_object]]
        primitive[~is_object] = -1
        return {
            "range": t,
            "kind": kind,
            "labels": labels,
            "reflectivity": reflectivity,
            "normals": hit["primitive_normals"],
            "primitive": primitive,
        }

    def cast_beyond(self, rays: np.ndarray, start: np.ndarray) -> dict[str, np.ndarray]:
        """Static hits of ``rays`` counted from ``start`` + EPSILON along them; ranges stay
        measured from the rays' own origins."""
        begin = start + EPSILON
        moved = rays.copy()
        moved[:, :3] += rays[:, 3:] * begin[:, None].astype(np.float32)
        hit = self.cast_static(moved)
        hit["range"] = hit["range"] + begin
        return hit

    def solid(self, primitive: np.ndarray) -> np.ndarray:
        """Index of the solid each object triangle belongs to (-1 where none)."""
        return np.where(primitive >= 0, self.object_solid[np.maximum(primitive, 0)], -1)

    def material(self, primitive: np.ndarray) -> np.ndarray:
        return np.where(primitive >= 0, self.object_material[np.maximum(primitive, 0)], 0)

    def add_agents(self, hit: dict, rays: np.ndarray, agents: tuple, rows=slice(None)) -> None:
        """Let agent hits nearer than the static hit win (kind 3), for the rays ``rows``."""
        agent_vertices, agent_triangles, agent_labels, agent_reflectivity = agents
        if not len(agent_triangles):
            return
        scene = self._o3d.t.geometry.RaycastingScene()
        scene.add_triangles(
            self._o3d.core.Tensor(agent_vertices), self._o3d.core.Tensor(agent_triangles)
        )
        moving = self._cast(scene, rays[rows])
        index = np.arange(len(hit["range"]))[rows]
        nearer = moving["t_hit"] < hit["range"][index]
        chosen = index[nearer]
        hit["range"][chosen] = moving["t_hit"][nearer]
        hit["kind"][chosen] = 3
        primitive = moving["primitive_ids"].astype(np.int64)[nearer]
        hit["labels"][chosen] = agent_labels[primitive]
        hit["reflectivity"][chosen] = agent_reflectivity[primitive]
        hit["normals"][chosen] = moving["primitive_normals"][nearer]

    def cast(
        self,
        origin: np.ndarray,
        directions: np.ndarray,
        agents: tuple | list,
        resolve: Callable[["RayCaster", np.ndarray, dict], None] | None = None,
    ) -> dict[str, np.ndarray]:
        """Nearest hit per ray: range, kind (0 miss, 1 ground, 2 object, 3 agent), label, reflectivity, normal.

        ``origin`` is one point or one per ray; ``agents`` one mesh tuple, or a list of
        (rows, mesh tuple) for rays cast at different times. ``resolve`` may change the static
        hits (rays passing into vegetation, through glass) before the agents are added.
        """
        rays = np.concatenate([np.broadcast_to(origin, directions.shape), directions], 1).astype(
            np.float32
        )
        hit = self.cast_static(rays)
        if resolve is not None:
            resolve(self, rays, hit)
        for rows, mesh in [(slice(None), agents)] if isinstance(agents, tuple) else agents:
            self.add_agents(hit, rays, mesh, rows)
        return hit


def intensity(
    reflectivity: np.ndarray, normals: np.ndarray, directions: np.ndarray, rng: np.random.Generator
) -> np.ndarray:
    """Remission in [0, 1]: reflectivity times a soft incidence-angle falloff, plus noise."""
    cosine = np.abs(np.einsum("ij,ij->i", normals, directions))
    value = reflectivity * (0.35 + 0.65 * np.sqrt(cosine)) + rng.normal(0, 0.02, len(cosine))
    return np.clip(value, 0.0, 1.0).astype(np.float32)
