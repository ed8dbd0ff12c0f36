"""A spinning multi-beam LiDAR ray-cast with open3d's RaycastingScene.

Scans are snapshots at the frame time (like KITTI's motion-compensated scans), so they carry
no per-point times. Returns get Gaussian range noise, random dropout and an intensity from the
surface reflectivity and the incidence angle.
"""

from __future__ import annotations

import numpy as np

from staticmap.simulation.config import SensorConfig


def beam_elevations(beams: int) -> np.ndarray:
    """Elevation angles in radians, top beam first."""
    if beams == 64:  # HDL-64E: two blocks with 1/3 and 1/2 degree spacing
        upper = np.linspace(2.0, -8.33, 32)
        lower = np.linspace(-8.83, -24.33, 32)
        degrees = np.concatenate([upper, lower])
    elif beams == 32:  # HDL-32E
        degrees = np.linspace(10.67, -30.67, 32)
    elif beams == 16:  # VLP-16
        degrees = np.linspace(15.0, -15.0, 16)
    else:
        degrees = np.linspace(2.0, -24.9, beams)
    return np.deg2rad(degrees)


def ray_directions(config: SensorConfig, phase: float) -> np.ndarray:
    """Unit directions (beams*columns, 3) in the sensor frame, column-major like a spin."""
    elevation = beam_elevations(config.beams)
    azimuth = phase + np.arange(config.columns) * 2 * np.pi / config.columns
    el, az = np.meshgrid(elevation, azimuth, indexing="xy")
    return np.stack([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], -1).reshape(-1, 3)


class RayCaster:
    """Casts a scan into one static scene and one per-frame scene of moving agents."""

    def __init__(self, ground: tuple[np.ndarray, np.ndarray], objects: tuple) -> None:
        import open3d as o3d

        self._o3d = o3d
        self.static = o3d.t.geometry.RaycastingScene()
        self.ground_id = self.static.add_triangles(o3d.core.Tensor(ground[0]), o3d.core.Tensor(ground[1]))
        vertices, triangles, self.object_labels, self.object_reflectivity = objects
        self.objects_id = self.static.add_triangles(o3d.core.Tensor(vertices), o3d.core.Tensor(triangles))

    def _cast(self, scene, rays: np.ndarray) -> dict[str, np.ndarray]:
        result = scene.cast_rays(self._o3d.core.Tensor(rays))
        return {key: result[key].numpy() for key in ("t_hit", "geometry_ids", "primitive_ids", "primitive_normals")}

    def cast(self, origin: np.ndarray, directions: np.ndarray, agents: tuple) -> dict[str, np.ndarray]:
        """Nearest hit per ray: range, kind (0 miss, 1 ground, 2 object, 3 agent), label, reflectivity, normal."""
        rays = np.concatenate([np.broadcast_to(origin, directions.shape), directions], 1).astype(np.float32)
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
        normals = hit["primitive_normals"]
        agent_vertices, agent_triangles, agent_labels, agent_reflectivity = agents
        if len(agent_triangles):
            scene = self._o3d.t.geometry.RaycastingScene()
            scene.add_triangles(self._o3d.core.Tensor(agent_vertices), self._o3d.core.Tensor(agent_triangles))
            moving = self._cast(scene, rays)
            nearer = moving["t_hit"] < t
            t[nearer] = moving["t_hit"][nearer]
            kind[nearer] = 3
            primitive = moving["primitive_ids"].astype(np.int64)[nearer]
            labels[nearer] = agent_labels[primitive]
            reflectivity[nearer] = agent_reflectivity[primitive]
            normals[nearer] = moving["primitive_normals"][nearer]
        return {"range": t, "kind": kind, "labels": labels, "reflectivity": reflectivity, "normals": normals}


def intensity(reflectivity: np.ndarray, normals: np.ndarray, directions: np.ndarray,
              rng: np.random.Generator) -> np.ndarray:
    """Remission in [0, 1]: reflectivity times a soft incidence-angle falloff, plus noise."""
    cosine = np.abs(np.einsum("ij,ij->i", normals, directions))
    value = reflectivity * (0.35 + 0.65 * np.sqrt(cosine)) + rng.normal(0, 0.02, len(cosine))
    return np.clip(value, 0.0, 1.0).astype(np.float32)
