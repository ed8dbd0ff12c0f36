"""The online mapper's settings (``OnlineMapper``, ``staticmap stream``): the build's sections
for the stages it shares, and the ``online`` section of its own."""

from __future__ import annotations

from pydantic import BaseModel, Field

from staticmap.crop.view import CropConfig
from staticmap.integrator.config import IntegratorConfig
from staticmap.labelers.config import LabelerConfig
from staticmap.pipeline.ground import GroundConfig
from staticmap.poses.odometry_config import OdometryConfig


class OnlineSettings(BaseModel):
    refresh: int = Field(
        20,
        ge=1,
        description="scans between rebuilds of the free-space window: voxels that appeared "
        "since the last rebuild are seen free only by the scans after the next one",
    )
    margin: float = Field(
        20.0,
        gt=0.0,
        description="metres beyond free_space_range that the free-space window reaches; it is "
        "rebuilt when the sensor has moved this far from the window's centre",
    )
    background: bool = Field(
        True,
        description="predict MambaMOS windows, and build the next free-space window, in "
        "threads beside add() (torch and the kernels release the GIL: they run on another core "
        "while the next scans are registered and integrated); a scan's labels then come with a "
        "later add()",
    )
    sensor_process: bool = Field(
        True,
        description="register each scan (KISS-ICP) and segment its ground in a process of "
        "its own while the mapper integrates and casts the scan before (kiss-icp and "
        "Patchwork++ hold the GIL: a thread would not run beside them); each scan goes into "
        "the map during the next add() (or the next map, save or close)",
    )
    ray_stride: int = Field(
        2,
        ge=1,
        description="every how many points a ray is cast as the scans come (half the rays: "
        "half the cost of the cast that each scan pays); the final pass of close() casts "
        "every integrator.ray_stride-th point, as the build does",
    )
    final_pass: bool = Field(
        True,
        description="close() casts every scan again into the finished map (the batch "
        "free-space pass): voxels that appeared after a scan passed count its rays too, so the "
        "final map is the batch decision for the online poses and labels (a pass over the "
        "whole drive, once)",
    )


class OnlineConfig(BaseModel):
    labeler: LabelerConfig = LabelerConfig()
    integrator: IntegratorConfig = IntegratorConfig(holdout_every=0)
    odometry: OdometryConfig = Field(
        default_factory=lambda: OdometryConfig(max_num_threads=1),
        description="kiss-icp on one thread: the mapper's other stages fill the other cores",
    )
    crop: CropConfig = Field(
        default_factory=lambda: CropConfig(ego="box"),
        description="the sensor-frame crop of every scan; 'auto' needs the whole drive, "
        "so online crops the box (and min_range) only",
    )
    ground: GroundConfig = Field(default_factory=GroundConfig)
    online: OnlineSettings = OnlineSettings()
