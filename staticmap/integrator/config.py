"""Settings of the voxel map integrator."""

from __future__ import annotations

from pydantic import BaseModel, Field


class PersistenceGuardConfig(BaseModel):
    """When MOS evidence may not remove a voxel: it is hit in place, scan after scan, while the
    sensor moves. Free-space evidence (the voxel seen through) removes it all the same."""

    enabled: bool = Field(
        True,
        description="MOS evidence cannot remove persistently hit voxels; needs the "
        "free-space pass (use_free_space), whose rays tell which scans saw a cell empty",
    )
    cell_size: float = Field(
        0.3,
        gt=0.0,
        description="horizontal cell edge (metres) over which hits are counted: a "
        "0.1 m voxel of a surface at 20 m is hit by only some scans (beams 0.14 m apart), a "
        "0.3 m cell by most",
    )
    cell_height: float = Field(
        0.15,
        gt=0.0,
        description="vertical cell edge (metres): finer than the horizontal one so "
        "that the ground does not vouch for the wheels and feet above it (0.3 m cells kept 26 "
        "moving points of simulated seed 31 against MOS, 0.15 m cells 2)",
    )
    min_hit_ratio: float = Field(
        0.7,
        gt=0.0,
        le=1.0,
        description="share of the scans that observed the cell (hit it, or "
        "saw an occupied voxel of it free without a hit) that hit it: 'most' of them; a walker "
        "or car passing through leaves its cells seen free before and after",
    )
    min_hit_scans: int = Field(
        5, ge=1, description="scans that hit the cell: fewer say nothing about persistence"
    )
    min_span: float = Field(
        0.4,
        ge=0.0,
        description="seconds between the first and the last hit (5 scans at 10 Hz): "
        "longer spans lost real static structure on KITTI-360 (the ego passes it at 10 m/s), "
        "while the viewpoint change below is what tells stopped agents apart",
    )
    min_travel: float = Field(
        1.0,
        ge=0.0,
        description="metres the sensor travelled between the first and the last hit: "
        "a standstill sensor cannot tell a person who stands from one who walks past, so it "
        "never guards (pose jitter of a few centimetres must not count as travel)",
    )
    min_viewpoint_change: float = Field(
        20.0,
        ge=0.0,
        le=180.0,
        description="degrees between the directions the cell was seen "
        "from at its first and last hit: static structure beside the street is passed and seen "
        "from the side, while agents that the ego follows or meets along the street are seen "
        "along much the same line of sight",
    )


class NearGuardConfig(BaseModel):
    """The near guard's cells and what makes one persistent (``integrator.near_guard``)."""

    cell_size: float = Field(1.0, gt=0.0, description="horizontal cell edge, metres")
    cell_height: float = Field(0.5, gt=0.0, description="vertical cell edge, metres")
    min_hit_scans: int = Field(3, ge=1, description="scans that hit the cell (non-ground points)")
    min_hit_ratio: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="share of the scans that observed the cell (hit it, or saw an "
        "occupied voxel of it free) that hit it: a stream of cars passing one place is seen "
        "through between them",
    )
    min_travel: float = Field(
        1.0, ge=0.0, description="metres the sensor travelled between the first and last hit"
    )
    min_viewpoint_change: float = Field(
        20.0,
        ge=0.0,
        le=180.0,
        description="degrees between the directions the cell was seen from at its first "
        "and last hit",
    )


class GroundFreeSpaceConfig(BaseModel):
    """How free space and MOS treat the ground (points a segmenter marks per scan: the build's
    ``ground`` section). Rays graze the ground they fly over; on sparse, low-rate scans a
    little pose or terrain error lets them cut into it."""

    margin: float = Field(
        0.5,
        ge=0.0,
        description="metres: a ground voxel is seen free only by rays that end at "
        "least this far below it (they passed under the ground as it was seen: a car's "
        "underside marked ground, say); every other ray that reaches it grazes it",
    )
    band: float = Field(
        0.1,
        ge=0.0,
        description="metres above the ground: a ray that ends on the ground marks "
        "nothing free while it is this close above a flat ground, band / sin(depression) "
        "before its end (1.1 m at 20 m range from 1.8 m up): the voxels there hold ground "
        "returns the segmenter missed and curbs. Void needs the d_p neighbourhood seen free, "
        "so the band keeps the lowest band + d_p voxels of objects: a wider band keeps more "
        "of them as ghosts",
    )
    known_surface: bool = Field(
        False,
        description="the ground voxels under a voxel count as seen in its d_p test "
        "(known surface, not the unknown space the dilation is for), so the lowest voxels of "
        "an object that stood on the road can be void, at the cost of more road removed",
    )
    max_share: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="the ground end tolerance is at most this share of the ray's range",
    )
    range_growth: float = Field(
        0.0,
        ge=0.0,
        description="metres of end tolerance per metre of range, every ray: the "
        "spacing of the beams (radians; at range r the surface between two beams is r x this "
        "from either); 0 = none. The build derives it from the scans (build.derived)",
    )
    mos_margin: float = Field(
        8.0,
        ge=0.0,
        description="log-odds added to the MOS threshold for ground points (in a "
        "voxel with ground from mos_scans scans): MOS must be much surer to remove the road, "
        "which a network flags at its threshold far more often than it flags it with "
        "certainty",
    )
    carried_column: float = Field(
        0.4,
        ge=0.0,
        description="metres: ground points in a column this wide under a point MOS "
        "flags 0.05-2 m above them need only the plain threshold, not mos_margin: the wheels "
        "and feet of a mover that the segmenter took for ground (integrator.carried); 0 = off",
    )
    mos_scans: int | None = Field(
        None,
        ge=1,
        description="scans that must have found ground in a voxel before MOS needs "
        "mos_margin more there: the road comes back scan after scan, the feet and wheels the "
        "segmenter takes for ground move on. None: 2 where the map's ground voxels are found "
        "by 2 scans or more (median), else 1 (sparse keyframes such as nuScenes' 2 Hz see "
        "the road once)",
    )


class IntegratorConfig(BaseModel):
    voxel_size: float = Field(0.1, gt=0.0, le=10.0, description="voxel edge in metres")
    max_points_per_voxel: int = Field(
        12,
        ge=0,
        description="points the raw map keeps per voxel (0: no cap), first come first "
        "kept: bounds the map by the mapped area, not the drive's length. A plane crosses 9 or "
        "more of a voxel's 27 sub-cells (cap_cells 3); 12 kept the removal scores of "
        "compare_removal's sequences with half the points",
    )
    cap_cells: int = Field(
        3,
        ge=0,
        le=4,
        description="sub-cells per voxel axis, each holding at most one kept "
        "point (0: no such rule): the kept points spread over the voxel, so every input point "
        "keeps a map point near it (3: 3.3 cm sub-cells, within the 5 cm that the DynamicMap "
        "scoring and the ghost count use). First-come points, often of one scan line, cover a "
        "voxel worse",
    )
    use_mos: bool = Field(True, description="drop points the labeler judges moving")
    mos_min_range: float = Field(
        0.0,
        ge=0.0,
        description="metres: MOS flags on points nearer than this to their scan's sensor do "
        "not count where the near guard finds the place persistent (free space still removes "
        "such points): where the sensor travels metres between scans, near static structure is "
        "new in every scan and the network takes it for motion (integrator/near_guard.py). "
        "0 = off; the build derives it from the travel between scans "
        "(build.derived.mos_near_travel)",
    )
    near_guard: NearGuardConfig = Field(
        default_factory=NearGuardConfig,
        description="the near guard's coarse cells (only with mos_min_range)",
    )
    use_free_space: bool = Field(True, description="drop points in voxels that rays see through")
    ground: GroundFreeSpaceConfig = Field(
        default_factory=GroundFreeSpaceConfig,
        description="ground-safe free space and MOS: ground voxels cleared only from below, an "
        "end tolerance that grows with range and grazing incidence",
    )
    guard: PersistenceGuardConfig = Field(
        default_factory=PersistenceGuardConfig,
        description="persistence guard: what the map keeps seeing in place is static, whatever "
        "the network says",
    )
    holdout_every: int = Field(
        10,
        ge=0,
        description="every n-th scan's rays are held out of the removal and only count "
        "the kept points they see through: a label-free ghost estimate that is not circular "
        "(0: none held out, all rays remove; 10 keeps 90 % of the free-space evidence)",
    )
    sensor_noise: float = Field(
        0.25,
        ge=0.0,
        description="d_s: the last metres of each ray before its hit mark nothing free",
    )
    pose_error: int = Field(
        1,
        ge=0,
        le=3,
        description="d_p in voxels: hits and unknown space are dilated by this much "
        "(with ground-truth poses)",
    )
    estimated_pose_error: int = Field(
        2,
        ge=0,
        le=3,
        description="d_p with estimated poses (odometry, smoothed): their error "
        "lets rays see through static surfaces at d_p = 1",
    )
    refined_pose_residual: float = Field(
        0.75,
        ge=0.0,
        description="estimated poses that the scan-to-map refinement (poses.chain.refine) left "
        "with a median point-to-plane residual of at most this many cm take pose_error, not "
        "estimated_pose_error",
    )
    min_free_scans: int = Field(
        1, ge=1, description="scans that must see a voxel free before its points are dropped"
    )
    free_neighbours: float = Field(
        1.0,
        ge=0.0,
        le=1.0,
        description="share of the d_p neighbourhood that must be seen free too (1: all, DUFOMap)",
    )
    free_space_range: float = Field(
        60.0, gt=0.0, description="free space is marked up to this range"
    )
    ray_step: float = Field(1.0, gt=0.0, le=1.0, description="ray sample spacing, in voxel sizes")
    ray_stride: int = Field(1, ge=1, description="cast every n-th ray of a scan")
    free_space_tile_voxels: int = Field(
        3_000_000,
        ge=1,
        description="occupied voxels whose free space is tracked at once: the "
        "pass runs over groups of 19.2 m tiles of at most this many voxels, each cast by the "
        "scans within free_space_range of it. A group costs about 220 bytes a voxel at d_p = 2, "
        "on top of the map's resident areas and pages (which follow the sensor's surroundings, "
        "not the map); a drive around a few blocks stays one group, cast once, while a smaller "
        "budget casts most scans once per group",
    )
    chunk_samples: int = Field(
        500_000,
        ge=10_000,
        description="ray samples at once in benchmarks/check_free_space.py's numpy reference "
        "only; the build's compiled ray loop holds no samples, so it does not change a build",
    )

    def for_pose_source(
        self, pose_source: str, residual_cm: float | None = None
    ) -> "IntegratorConfig":
        """These settings for poses of ``pose_source``: d_p is ``estimated_pose_error`` unless
        the poses are the ground truth or the refinement measured them as tight
        (``residual_cm``, its median residual, at most ``refined_pose_residual``); odometry's
        error lets rays see through surfaces."""
        if pose_source == "ground-truth" and residual_cm is None:
            return self  # as given (refined given poses follow their residual)
        if residual_cm is not None and residual_cm <= self.refined_pose_residual:
            return self
        return self.model_copy(update={"pose_error": self.estimated_pose_error})
