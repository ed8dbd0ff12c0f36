"""The voxel map integrator: hashed voxels in the world frame, MOS and free-space evidence.

``VoxelMapIntegrator`` takes scans in the world frame one at a time (``add_scan``), then
casts the free-space rays of every scan (``integrate_free_space``) and decides which points
are moving (``decide``). The static map is a subset of the input points, never voxel centres.
"""

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.map import MapResult, VoxelMapIntegrator
from staticmap.integrator.voxels import VoxelIndex

__all__ = ["IntegratorConfig", "MapResult", "VoxelIndex", "VoxelMapIntegrator"]
