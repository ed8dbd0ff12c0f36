"""A start from standstill: point-to-plane refinement while the local map is one viewpoint's.

At rest, every scan draws the same rings on the road, and kiss-icp's local map holds only
those. When the car moves off (and pitches as it accelerates), the rings move with the sensor;
point-to-point ICP matches ring to ring and slips: on the demo drive it estimated steps of
0.09-0.48 m while the car moved 1-5.5 cm (steps off by up to 0.42 m, the trajectory 0.47 m).
Point-to-plane residuals let points slide along the road, so the same scans register within
millimetres (``staticmap.poses.planes``).

A drive starts slowly when its first step is under ``slow_step`` metres; from then until it
has travelled ``start_distance`` metres, each kiss-icp result is refined point-to-plane against
the local map, where the map's planes hold every direction of the pose. A drive that starts at
speed is never refined: kiss-icp's result stands as it is.
"""

from __future__ import annotations

import logging

import numpy as np

from staticmap.poses.fit_quality import measure_fit
from staticmap.poses.plane_icp import refine_point_to_plane
from staticmap.poses.planes import PlaneReference

log = logging.getLogger(__name__)

# Correspondence distance and Cauchy kernel of the refinement, in voxel sizes.
MAX_DISTANCE_VOXELS = 1.0
KERNEL_VOXELS = 0.15
# The refinement is taken only where the planes hold every direction of the pose: the weakest
# eigenvalue of its normalised information (``fit_quality``) at least this. Dense scans of
# streets give 0.03-0.14; sparse scans, where few neighbourhoods are planes, 0.003, and there
# the refinement was worse than kiss-icp (1-3 cm steps against 1 mm).
MIN_WEAKEST = 0.01


class SlowStart:
    """Decides, scan by scan, whether the start of the drive needs the refinement, and does it."""

    def __init__(self, enabled: bool, slow_step: float, start_distance: float, voxel_size: float):
        self.enabled = enabled
        self.slow_step = slow_step
        self.start_distance = start_distance
        self.voxel_size = voxel_size
        self.travelled = 0.0
        self.active: bool | None = None  # decided at the first step
        self.refined = 0

    def wants(self, step: float) -> bool:
        """True while the drive started slowly and is still near where it started. ``step`` is
        kiss-icp's estimate of this scan's step (metres)."""
        if not self.enabled:
            return False
        if self.active is None:
            self.active = step < self.slow_step
            if self.active:
                log.debug("slow start (first step %.2f m): refining point-to-plane", step)
        return self.active and self.travelled < self.start_distance

    def refine(self, source: np.ndarray, pose: np.ndarray, map_points: np.ndarray) -> np.ndarray:
        """The pose of ``source`` (sensor frame) refined against the local map's points."""
        if len(map_points) < 3:
            return pose
        reference = PlaneReference(map_points)
        refined, converged = refine_point_to_plane(
            source,
            pose,
            reference,
            max_distance=MAX_DISTANCE_VOXELS * self.voxel_size,
            kernel=KERNEL_VOXELS * self.voxel_size,
        )
        if not converged:
            log.debug("slow start: point-to-plane did not converge, kiss-icp's pose kept")
            return pose
        distance = MAX_DISTANCE_VOXELS * self.voxel_size
        held = measure_fit(source, refined, reference, distance, distance).weakest
        if not held >= MIN_WEAKEST:
            log.debug("slow start: the planes hold the pose weakly (%.4f), kiss-icp's kept", held)
            return pose
        self.refined += 1
        return refined

    def advance(self, step: float) -> None:
        """Count the scan's final step (metres) towards the distance travelled."""
        self.travelled += step
