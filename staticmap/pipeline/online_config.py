"""The online mapper's settings (``OnlineMapper``, ``staticmap stream``): the build's sections
for the stages it shares, and the ``online`` section of its own."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from staticmap.crop.view import CropConfig
from staticmap.integrator.config import IntegratorConfig
from staticmap.labelers.config import LabelerConfig
from staticmap.pipeline.derived import DerivedConfig
from staticmap.pipeline.ground import GroundConfig
from staticmap.poses.odometry_config import OdometryConfig
from staticmap.poses.refine import RefineConfig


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
    labeler_process: bool = Field(
        True,
        description="with background: predict the MambaMOS windows in a process of their "
        "own, not a thread (the mapper's compiled kernels hold the GIL that the network's "
        "thread needs between its torch calls: 2.2-3.1 s a window on a 64-beam drive in a "
        "thread)",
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
        description="close() integrates every scan again with the settings the build derives "
        "from the whole drive (derived) and, for odometry poses, the poses refined against the "
        "scans on both sides (refine), then casts every scan into the finished map (the batch "
        "free-space pass): the final map is the batch decision for these poses and the causal "
        "labels (a pass over the whole drive, once)",
    )


# The online mapper's own defaults, as subclasses: a YAML section that sets other fields of one
# keeps them (a field default of the section would be lost with any section given).
class OnlineLabelerConfig(LabelerConfig):
    stride: int = Field(
        8,
        ge=1,
        description="k: predict the window that ends at every k-th scan; each scan takes its "
        "belief from the first window that holds it (8: causal moving IoU 96.9 / 94.0 on the "
        "held-out 64- / 32-beam seeds against 95.8 / 93.1 with 4, at half the network's cost; "
        "docs/benchmarks.md). At most the window",
    )


class OnlineOdometryConfig(OdometryConfig):
    max_num_threads: int = Field(
        1, ge=0, description="kiss-icp threads: one, the mapper's other stages fill the cores"
    )


class OnlineCropConfig(CropConfig):
    ego: Literal["auto", "box", "off"] = Field(
        "box",
        description="the ego vehicle's own returns: box (the box only) or off; auto finds "
        "the cells hit in place across the whole drive, so online it crops the box, as box",
    )


class OnlineIntegratorConfig(IntegratorConfig):
    holdout_every: int = Field(
        0, ge=0, description="no scan held out online: every ray removes (see the build's)"
    )


class OnlineConfig(BaseModel):
    labeler: OnlineLabelerConfig = OnlineLabelerConfig()
    integrator: OnlineIntegratorConfig = OnlineIntegratorConfig()
    odometry: OnlineOdometryConfig = OnlineOdometryConfig()
    crop: OnlineCropConfig = OnlineCropConfig()
    ground: GroundConfig = Field(default_factory=GroundConfig)
    derived: DerivedConfig = DerivedConfig()  # at close, from the whole drive (final_pass)
    refine: RefineConfig = RefineConfig()  # odometry poses at close (final_pass)
    online: OnlineSettings = OnlineSettings()
