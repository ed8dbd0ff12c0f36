"""The effective configuration of ``staticmap build``: labeler, integrator, poses, output."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, Field

from staticmap.adapt.config import BuildAdaptConfig
from staticmap.crop.view import CropConfig
from staticmap.integrator.config import IntegratorConfig
from staticmap.labelers.config import LabelerConfig
from staticmap.pipeline.derived import DerivedConfig
from staticmap.pipeline.ground import GroundConfig
from staticmap.poses.pipeline import PosesConfig


class PoseSourceConfig(BaseModel):
    """The build's ``poses`` section: where the poses come from, and the settings of
    ``staticmap poses`` (``PosesConfig``) when the build estimates them."""

    source: Literal["odometry", "smoothed", "ground-truth"] = Field(
        "smoothed",
        description="odometry (KISS-ICP), smoothed (pose graph with loop closures) or the "
        "sequence's ground-truth poses",
    )
    check_poses: bool = Field(
        True,
        description="measure each scan's fit at the map's poses against the scans before it: "
        "the given ones with source ground-truth (report.json registration.quality), the "
        "smoothed ones where loop closures moved them (registration.smoothed_quality); one "
        "more pass over the scans. The odometry's own fit is always measured",
    )
    refine_given: bool = Field(
        True,
        description="with source ground-truth: register the given poses scan to map as the "
        "estimated ones are (poses.chain.refine) and take the refined poses where that lowers "
        "their median residual by more than a fifth (report.json registration.refinement); "
        "d_p then follows the refined residual. Exact poses stay as given (a round on the "
        "coarse planes finds that first)",
    )
    chain: PosesConfig = Field(
        default_factory=PosesConfig,
        description="odometry, loop closure and pose graph settings (those of staticmap poses)",
    )


class OutputConfig(BaseModel):
    format: Literal["ply", "dynamicmap"] = Field(
        "ply", description="dynamicmap also writes the clean map as <method>_output.pcd"
    )
    method_name: str = Field("staticmap", description="<method> of the dynamicmap output name")
    labels: bool = Field(True, description="write labels/NNNNNN.label (251 moving, 9 static)")
    picture: bool = Field(True, description="write report.png")
    picture_points: int = Field(200_000, ge=1000, description="points drawn per view at most")


class PipelineConfig(BaseModel):
    labeler_process: bool = Field(
        True,
        description="run the MambaMOS labeler in a process of its own, beside odometry, "
        "integration and the free-space pass (on 2 cores the build's wall time is then about "
        "the longer of the two, not their sum); false: everything in one process, one stage "
        "after the other. The oracle and none labelers always run in the build's process",
    )
    share_free_space: bool = Field(
        True,
        description="the labeler process casts part of the free-space pass once it has "
        "labelled (both cores on the pass's end); it builds its own copy of the pass's tracked "
        "voxels, so false saves that memory (about half the worker's peak)",
    )


class BuildConfig(BaseModel):
    labeler: LabelerConfig = LabelerConfig()
    integrator: IntegratorConfig = IntegratorConfig()
    poses: PoseSourceConfig = PoseSourceConfig()
    output: OutputConfig = OutputConfig()
    adapt: BuildAdaptConfig = Field(
        default_factory=BuildAdaptConfig,
        description="self-adaptation of the MambaMOS weights to the drive",
    )
    pipeline: PipelineConfig = PipelineConfig()
    crop: CropConfig = Field(
        default_factory=CropConfig,
        description="the sensor-frame crop before every stage: "
        "too-near returns and the ego vehicle's own (staticmap.crop)",
    )
    ground: GroundConfig = Field(
        default_factory=GroundConfig,
        description="ground points per scan (Patchwork++), which "
        "free space and MOS treat with care (integrator.ground)",
    )
    derived: DerivedConfig = Field(
        default_factory=DerivedConfig,
        description="free-space and guard settings derived "
        "from the drive (beam spacing, travel between scans), written into config.yaml",
    )
