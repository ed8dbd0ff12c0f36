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
    odometry: OdometryConfig = OdometryConfig()
    crop: CropConfig = Field(
        default_factory=lambda: CropConfig(ego="box"),
        description="the sensor-frame crop of every scan; 'auto' needs the whole drive, "
        "so online crops the box (and min_range) only",
    )
    ground: GroundConfig = Field(default_factory=GroundConfig)
    online: OnlineSettings = OnlineSettings()
