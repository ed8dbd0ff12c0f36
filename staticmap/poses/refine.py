"""Scan-to-map refinement: each scan registered again, point-to-plane, to the scans around it.

The odometry registers a scan to the map of the scans before it only, so an error of one scan
stays in the map the next ones are fitted to. After the pose graph, every scan is registered
again to the map of the scans around it (``neighbours`` on each side, at their smoothed poses:
voxel planes, ``NeighbourPlanes``) with its own points taken out; all scans move at once (a
Jacobi round), the first keeps its pose (the gauge), and the rounds repeat: ``coarse_rounds``
on 1 m planes, then ``rounds`` on 0.5 m ones. Point-to-plane and the Cauchy kernel keep moving
objects out of the fit: their surfaces are not where the neighbours saw them, so they match no
plane within ``max_distance`` or weigh little.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

import numpy as np
from pydantic import BaseModel, Field

from staticmap.poses.plane_icp import refine_point_to_plane
from staticmap.poses.planes import PlaneMatches, plane_axes
from staticmap.poses.trajectory import umeyama_alignment

log = logging.getLogger(__name__)

# A scan whose residual after the refinement is over this many times the drive's median fits
# the others poorly: named in a warning and in report.json (``poor_scans``).
POOR_FACTOR = 3.0
POOR_MARGIN_CM = 1.0  # and over the median by this much: a drive of tight fits has a low median


class RefineConfig(BaseModel):
    """Settings of the scan-to-map refinement (``poses.refine``)."""

    enabled: bool = Field(True, description="refine every scan's pose against its neighbours")
    neighbours: int = Field(30, ge=1, description="scans on each side that form the map")
    coarse_rounds: int = Field(
        2, ge=0, description="Jacobi rounds over all scans on planes of coarse_voxel first"
    )
    coarse_voxel: float = Field(
        1.0, gt=0, description="voxel of the coarse rounds' planes (and their farthest match), m"
    )
    rounds: int = Field(1, ge=1, description="Jacobi rounds over all scans on map_voxel planes")
    source_voxel: float = Field(0.5, gt=0, description="voxel of the registered points, m")
    reference_voxel: float = Field(0.3, gt=0, description="voxel of the map's points, m")
    map_voxel: float = Field(0.5, gt=0, description="voxel of the map's planes, m")
    max_distance: float = Field(0.5, gt=0, description="farthest correspondence, m")
    kernel: float = Field(0.1, gt=0, description="Cauchy kernel of the residuals, m")
    iterations: int = Field(8, ge=1, description="Gauss-Newton steps per scan and round")
    block: int = Field(30, ge=1, description="scans registered to one map")


@dataclass
class RefineResult:
    """Refined poses and what the refinement did."""

    poses: np.ndarray
    residual_before_cm: float  # median |point-to-plane residual| of the matched points
    residual_after_cm: float
    # per scan, the rigid motion of the whole drive taken out
    correction_cm: np.ndarray = field(default_factory=lambda: np.zeros(0))
    seconds: float = 0.0
    # per scan, the median |residual| after (NaN: no match): its fit to the others, measured
    scan_residual_cm: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def poor_scans(self) -> list[int]:
        """Scans that fit the others after the refinement far worse than the drive's usual:
        over ``POOR_FACTOR`` times the median scan's residual and ``POOR_MARGIN_CM`` over it,
        or with no match at all."""
        residual = self.scan_residual_cm
        usual = np.nanmedian(residual) if np.isfinite(residual).any() else np.nan
        poor = ~(residual <= max(POOR_FACTOR * usual, usual + POOR_MARGIN_CM))
        return np.flatnonzero(poor).tolist()

    def as_dict(self) -> dict:
        correction = self.correction_cm
        return {
            "residual_before_cm": round(self.residual_before_cm, 3),
            "residual_after_cm": round(self.residual_after_cm, 3),
            "correction_median_cm": round(float(np.median(correction)), 3)
            if len(correction)
            else None,
            "correction_max_cm": round(float(np.max(correction)), 3) if len(correction) else None,
            "seconds": round(self.seconds, 2),
            "poor_scans": self.poor_scans,
            "scan_residual_cm": [
                round(float(r), 3) if np.isfinite(r) else None for r in self.scan_residual_cm
            ],
        }


def _voxel_keys(points: np.ndarray, voxel: float) -> np.ndarray:
    """One int64 per point: its voxel's integer coordinates packed (21 bits each)."""
    cells = np.floor(points / voxel).astype(np.int64) + (1 << 20)
    return (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]


Moments = tuple[np.ndarray, np.ndarray]  # sorted unique voxel keys, (K, 10) sums per key


def _summed(keys: np.ndarray, values: np.ndarray) -> Moments:
    """Sorted unique ``keys`` and the sum of ``values`` rows per key."""
    order = np.argsort(keys)
    keys, values = keys[order], values[order]
    first = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]]) if len(keys) else np.zeros(0, int)
    return keys[first], np.add.reduceat(values, first, axis=0) if len(first) else values[:0]


def scan_moments(cloud: np.ndarray, voxel: float) -> Moments:
    """Per voxel of a world-frame cloud: (count, sum x, y, z, sum xx, xy, xz, yy, yz, zz), the
    coordinates taken within the voxel (exact sums, and the same origin for every scan)."""
    keys = _voxel_keys(cloud, voxel)
    x, y, z = (cloud - np.floor(cloud / voxel) * voxel).T
    columns = (np.ones(len(keys)), x, y, z, x * x, x * y, x * z, y * y, y * z, z * z)
    return _summed(keys, np.stack(columns, axis=1))


class NeighbourPlanes:
    """The map of several scans as voxel planes (NDT-like moments per voxel, from every scan);
    a scan's points are matched (``without(scan).match``) to the plane of their voxel without
    the scan's own points: the moments add up, so its own share is taken out exactly."""

    def __init__(
        self, moments: dict[int, Moments], voxel: float, min_points: int = 5, planarity: float = 0.1
    ):
        """The map of the scans whose ``scan_moments`` (at ``voxel``) are given, by scan id."""
        self.voxel, self.min_points, self.planarity = voxel, min_points, planarity
        self.own = moments
        self.keys, self.stats = _summed(
            np.concatenate([k for k, _ in moments.values()]),
            np.concatenate([s for _, s in moments.values()]),
        )

    @classmethod
    def of_clouds(
        cls, clouds: list[np.ndarray], scan_ids: list[int], voxel: float = 0.5, **kwargs
    ) -> NeighbourPlanes:
        """The map of world-frame ``clouds``, one per scan id."""
        return cls({i: scan_moments(c, voxel) for i, c in zip(scan_ids, clouds)}, voxel, **kwargs)

    def without(self, scan: int) -> ScanPlanes:
        """This map as ``scan`` sees it: its own points taken out of every match."""
        return ScanPlanes(self, scan)

    def match(self, source: np.ndarray, pose: np.ndarray, max_distance: float) -> PlaneMatches:
        """Every scan's points in the planes (a scan matched here meets its own points)."""
        return self.without(-1).match(source, pose, max_distance)

    def voxel_planes(self, keys: np.ndarray, exclude: int) -> np.ndarray:
        """(K, 7) per sorted unique key: the centroid and normal of the points in the voxel,
        scan ``exclude``'s left out, and 1.0 where they are enough and planar (else 0.0)."""
        slot = np.minimum(np.searchsorted(self.keys, keys), len(self.keys) - 1)
        stats = np.where((self.keys[slot] == keys)[:, None], self.stats[slot], 0.0)
        if exclude in self.own:
            own_keys, own_stats = self.own[exclude]
            own = np.minimum(np.searchsorted(own_keys, keys), len(own_keys) - 1)
            mine = own_keys[own] == keys
            stats[mine] -= own_stats[own[mine]]
        count = np.maximum(stats[:, 0], 1.0)
        mean = stats[:, 1:4] / count[:, None]
        second = stats[:, [4, 5, 6, 5, 7, 8, 6, 8, 9]].reshape(-1, 3, 3) / count[:, None, None]
        variances, normals = plane_axes(second - np.einsum("mi,mj->mij", mean, mean))
        planar = (stats[:, 0] >= self.min_points) & (
            variances[:, 0] <= self.planarity * variances[:, 1]
        )
        cells = np.stack([(keys >> 42) & 0x1FFFFF, (keys >> 21) & 0x1FFFFF, keys & 0x1FFFFF], 1)
        corner = (cells - (1 << 20)) * self.voxel
        return np.c_[mean + corner, normals, planar]


class ScanPlanes:
    """``NeighbourPlanes`` without one scan's points (a ``PlaneReference`` for
    ``refine_point_to_plane``); it keeps the planes met so far: the steps of one registration
    meet the same voxels again."""

    def __init__(self, planes: NeighbourPlanes, scan: int):
        self.planes, self.scan = planes, scan
        self._known = np.zeros(0, np.int64)
        self._planes = np.zeros((0, 7))  # centroid, normal, planar

    def match(self, source: np.ndarray, pose: np.ndarray, max_distance: float) -> PlaneMatches:
        """``PlaneReference.match``: each point's voxel plane, the other scans' points only."""
        world = np.asarray(source, np.float64) @ pose[:3, :3].T + pose[:3, 3]
        keys, inverse = np.unique(_voxel_keys(world, self.planes.voxel), return_inverse=True)
        slot = np.minimum(np.searchsorted(self._known, keys), max(len(self._known) - 1, 0))
        new = ~(self._known[slot] == keys) if len(self._known) else np.ones(len(keys), bool)
        if new.any():
            self._known = np.r_[self._known, keys[new]]
            self._planes = np.r_[self._planes, self.planes.voxel_planes(keys[new], self.scan)]
            order = np.argsort(self._known)
            self._known, self._planes = self._known[order], self._planes[order]
        planes = self._planes[np.searchsorted(self._known, keys)][inverse]
        centroids, normals = planes[:, :3], planes[:, 3:6]
        residual = np.einsum("mi,mi->m", normals, world - centroids)
        matched = (planes[:, 6] > 0) & (np.abs(residual) <= max_distance)
        return PlaneMatches(matched, world[matched], centroids[matched], normals[matched])


def _pass(
    clouds: list[np.ndarray],
    sources: list[np.ndarray],
    poses: np.ndarray,
    config: RefineConfig,
    voxel: float,
    max_distance: float,
    refine: bool = True,
) -> tuple[np.ndarray, list[np.ndarray]]:
    """One Jacobi round on planes of ``voxel``: every scan refined against its neighbours at
    ``poses`` (or only matched, ``refine=False``). Returns the new poses and, per scan, the
    |residuals| before the step."""
    count, refined, residuals = len(poses), poses.copy(), []
    # each scan's voxel moments at its current pose, once a round: the blocks' maps share them
    moments = [scan_moments(c @ p[:3, :3].T + p[:3, 3], voxel) for c, p in zip(clouds, poses)]
    for first in range(0, count, config.block):
        scans = range(first, min(count, first + config.block))
        around = range(
            max(0, first - config.neighbours), min(count, scans[-1] + 1 + config.neighbours)
        )
        reference = NeighbourPlanes({j: moments[j] for j in around}, voxel)
        for i in scans:
            planes = reference.without(i)
            residuals.append(np.abs(planes.match(sources[i], poses[i], max_distance).residuals))
            if refine:
                refined[i], _ = refine_point_to_plane(
                    sources[i], poses[i], planes, max_distance, config.kernel, config.iterations
                )
    return refined, residuals


def refine_poses(
    clouds: list[np.ndarray], poses: np.ndarray, config: RefineConfig | None = None
) -> RefineResult:
    """``poses`` (N,4,4) refined so each scan's ``clouds[i]`` (sensor frame) fits the others'."""
    from kiss_icp.voxelization import voxel_down_sample

    config = config or RefineConfig()
    start = time.perf_counter()
    poses = np.array(poses, dtype=np.float64)
    original = poses.copy()
    sources = [voxel_down_sample(np.asarray(c, np.float64), config.source_voxel) for c in clouds]
    fine = (config.map_voxel, config.max_distance)
    _, before = _pass(clouds, sources, poses, config, *fine, refine=False)
    # coarse to fine: sparse scans (32 beams and fewer) fill few 0.5 m voxels enough for a
    # plane, and an error of several centimetres needs matches farther than 0.5 m
    coarse = (config.coarse_voxel, config.coarse_voxel)
    for voxel, distance in [coarse] * config.coarse_rounds + [fine] * config.rounds:
        refined, _ = _pass(clouds, sources, poses, config, voxel, distance)
        # the first scan keeps its pose: the refinement must not move the whole map
        poses = np.einsum("ij,njk->nik", original[0] @ np.linalg.inv(refined[0]), refined)
    _, after = _pass(clouds, sources, poses, config, *fine, refine=False)

    def median_cm(per_scan: list[np.ndarray]) -> float:
        values = np.concatenate(per_scan) if per_scan else np.zeros(0)
        return float(np.median(values) * 100.0) if len(values) else float("nan")

    scan_residual = np.array([np.median(r) * 100.0 if len(r) else np.nan for r in after])

    # how far each scan moved against the others: the rigid motion of the whole drive (the
    # first scan is held, a small turn about it moves far scans by metres) is taken out first
    align = umeyama_alignment(poses[:, :3, 3], original[:, :3, 3])
    moved = poses[:, :3, 3] @ align[:3, :3].T + align[:3, 3]
    correction = np.linalg.norm(moved - original[:, :3, 3], axis=1) * 100.0
    result = RefineResult(
        poses,
        median_cm(before),
        median_cm(after),
        correction,
        time.perf_counter() - start,
        scan_residual,
    )
    if result.poor_scans:
        log.warning(
            "scan-to-map refinement: %d scans fit the others poorly (median residual over "
            "%.0f times and %.0f cm over the drive's %.2f cm, or none matched): %s",
            len(result.poor_scans),
            POOR_FACTOR,
            POOR_MARGIN_CM,
            float(np.nanmedian(scan_residual)) if np.isfinite(scan_residual).any() else np.nan,
            ", ".join(str(i) for i in result.poor_scans[:20]),
        )
    log.info(
        "scan-to-map refinement: residual %.2f -> %.2f cm, correction median %.1f cm, %.1f s",
        result.residual_before_cm,
        result.residual_after_cm,
        float(np.median(correction)) if len(correction) else 0.0,
        result.seconds,
    )
    return result
