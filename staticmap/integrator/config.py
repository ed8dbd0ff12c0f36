"""Settings of the voxel map integrator."""

from __future__ import annotations

from pydantic import BaseModel, Field


class PersistenceGuardConfig(BaseModel):
    """When MOS evidence may not remove a voxel: it is hit in place, scan after scan, while the
    sensor moves. Free-space evidence (the voxel seen through) removes it all the same."""

    enabled: bool = Field(
        True, description="MOS evidence cannot remove persistently hit voxels; needs the "
        "free-space pass (use_free_space), whose rays tell which scans saw a cell empty")
    cell_size: float = Field(
        0.3, gt=0.0, description="horizontal cell edge (metres) over which hits are counted: a "
        "0.1 m voxel of a surface at 20 m is hit by only some scans (beams 0.14 m apart), a "
        "0.3 m cell by most")
    cell_height: float = Field(
        0.15, gt=0.0, description="vertical cell edge (metres): finer than the horizontal one so "
        "that the ground does not vouch for the wheels and feet above it (0.3 m cells kept 26 "
        "moving points of simulated seed 31 against MOS, 0.15 m cells 2)")
    min_hit_ratio: float = Field(
        0.7, gt=0.0, le=1.0, description="share of the scans that observed the cell (hit it, or "
        "saw an occupied voxel of it free without a hit) that hit it: 'most' of them; a walker "
        "or car passing through leaves its cells seen free before and after")
    min_hit_scans: int = Field(
        5, ge=1, description="scans that hit the cell: fewer say nothing about persistence")
    min_span: float = Field(
        0.4, ge=0.0, description="seconds between the first and the last hit (5 scans at 10 Hz): "
        "longer spans lost real static structure on KITTI-360 (the ego passes it at 10 m/s), "
        "while the viewpoint change below is what tells stopped agents apart")
    min_travel: float = Field(
        1.0, ge=0.0, description="metres the sensor travelled between the first and the last hit: "
        "a standstill sensor cannot tell a person who stands from one who walks past, so it "
        "never guards (pose jitter of a few centimetres must not count as travel)")
    min_viewpoint_change: float = Field(
        20.0, ge=0.0, le=180.0, description="degrees between the directions the cell was seen "
        "from at its first and last hit: static structure beside the street is passed and seen "
        "from the side (KITTI-360: 95 % of the cells kept against MOS turn by more than 22 "
        "deg), while agents that the ego follows or meets along the street are seen along much "
        "the same line of sight (at 15 deg instead of 20, 10x more moving points were kept)")


class GroundFreeSpaceConfig(BaseModel):
    """How free space and MOS treat the ground (points a segmenter marks per scan: the build's
    ``ground`` section). Rays graze the ground they fly over; on sparse, low-rate scans a
    little pose or terrain error lets them cut into it."""

    margin: float = Field(
        0.5, ge=0.0, description="metres: a ground voxel is seen free only by rays that end at "
        "least this far below it (they passed under the ground as it was seen: a car's "
        "underside marked ground, say); every other ray that reaches it grazes it")
    band: float = Field(
        0.1, ge=0.0, description="metres above the ground: a ray that ends on the ground marks "
        "nothing free while it is this close above a flat ground, band / sin(depression) "
        "before its end (1.1 m at 20 m range from 1.8 m up): the voxels there hold ground "
        "returns the segmenter missed and curbs. Void needs the d_p neighbourhood seen free, "
        "so the band keeps the lowest band + d_p voxels of objects: on nuScenes 0002 (ground "
        "truth poses, free space only) 0.3 m gave DA 58.0, 0.1 m 68.9, 0 71.0 with 0.24, 0.11 "
        "and 0.14 % of the ground removed")
    known_surface: bool = Field(
        False, description="the ground voxels under a voxel count as seen in its d_p test "
        "(known surface, not the unknown space the dilation is for), so the lowest voxels of "
        "an object that stood on the road can be void. On nuScenes 0002 (ground-truth poses, "
        "free space only) DA 69.6 instead of 68.9, but 0.26 instead of 0.11 % of the ground "
        "removed (0.52 % counting the ground beside a voxel too)")
    max_share: float = Field(
        0.5, gt=0.0, le=1.0, description="the ground end tolerance is at most this share of "
        "the ray's range")
    range_growth: float = Field(
        0.0, ge=0.0, description="metres of end tolerance per metre of range, every ray: the "
        "spacing of the beams (radians; at range r the surface between two beams is r x this "
        "from either); 0 = none. The build derives it from the scans (build.derived)")
    mos_margin: float = Field(
        8.0, ge=0.0, description="log-odds added to the MOS threshold for ground points (in a "
        "voxel with ground from mos_scans scans): MOS must be much surer to remove the road. "
        "On nuScenes 0002 MambaMOS flags 8,043 road points at the threshold, 826 at +4, 71 at "
        "+6 and none at +8")
    mos_scans: int | None = Field(
        None, ge=1, description="scans that must have found ground in a voxel before MOS needs "
        "mos_margin more there: the road comes back scan after scan, the feet and wheels the "
        "segmenter takes for ground move on. None: 2 where the map's ground voxels are found "
        "by 2 scans or more (median), else 1 (nuScenes' 2 Hz keyframes: 1; with 2 there, 1.26 "
        "instead of 0.17 % of the road removed on 0002; with 1 on simulated seed 31 at 10 Hz, "
        "DA 69.2 instead of 71.5)")


class IntegratorConfig(BaseModel):
    voxel_size: float = Field(0.1, gt=0.0, le=10.0, description="voxel edge in metres")
    max_points_per_voxel: int = Field(
        12, ge=0, description="points the raw map keeps per voxel (0: no cap), first come first "
        "kept: bounds the map by the mapped area, not the drive's length. A plane crosses 9 or "
        "more of a voxel's 27 sub-cells (cap_cells 3); 12 kept the AA of compare_removal's "
        "sequences (seed 31, free space only: 69.33 as with 60 points) with half the points")
    cap_cells: int = Field(
        3, ge=0, le=4, description="sub-cells per voxel axis, each holding at most one kept "
        "point (0: no such rule): the kept points spread over the voxel, so every input point "
        "keeps a map point near it (3: 3.3 cm sub-cells, within the 5 cm that the DynamicMap "
        "scoring and the ghost count use). First-come points, often of one scan line, cover a "
        "voxel worse: on seed 31, 8 of them a voxel kept 1.5 times the points of 2 sub-cells a "
        "side and lost more (SA 99.88 against 99.92)")
    use_mos: bool = Field(True, description="drop points the labeler judges moving")
    use_free_space: bool = Field(True, description="drop points in voxels that rays see through")
    ground: GroundFreeSpaceConfig = Field(
        default_factory=GroundFreeSpaceConfig,
        description="ground-safe free space and MOS: ground voxels cleared only from below, an "
        "end tolerance that grows with range and grazing incidence")
    guard: PersistenceGuardConfig = Field(
        default_factory=PersistenceGuardConfig,
        description="persistence guard: what the map keeps seeing in place is static, whatever "
        "the network says")
    holdout_every: int = Field(
        10, ge=0, description="every n-th scan's rays are held out of the removal and only count "
        "the kept points they see through: a label-free ghost estimate that is not circular "
        "(0: none held out, all rays remove; 10 keeps 90 % of the free-space evidence: on "
        "simulated seed 31 DA 87.08 instead of 87.41)")
    sensor_noise: float = Field(
        0.25, ge=0.0, description="d_s: the last metres of each ray before its hit mark nothing free"
    )
    pose_error: int = Field(
        1, ge=0, le=3, description="d_p in voxels: hits and unknown space are dilated by this much "
        "(with ground-truth poses)"
    )
    estimated_pose_error: int = Field(
        2, ge=0, le=3, description="d_p with estimated poses (odometry, smoothed): their error "
        "lets rays see through static surfaces at d_p = 1 (SA 97.9 instead of 99.6 on a simulated "
        "drive with KISS-ICP poses)"
    )
    min_free_scans: int = Field(
        1, ge=1, description="scans that must see a voxel free before its points are dropped"
    )
    free_neighbours: float = Field(
        1.0, ge=0.0, le=1.0,
        description="share of the d_p neighbourhood that must be seen free too (1: all, DUFOMap)",
    )
    free_space_range: float = Field(60.0, gt=0.0, description="free space is marked up to this range")
    ray_step: float = Field(1.0, gt=0.0, le=1.0, description="ray sample spacing, in voxel sizes")
    ray_stride: int = Field(1, ge=1, description="cast every n-th ray of a scan")
    free_space_tile_voxels: int = Field(
        3_000_000, ge=1, description="occupied voxels whose free space is tracked at once: the "
        "pass runs over groups of 19.2 m tiles of at most this many voxels, each cast by the "
        "scans within free_space_range of it. A group costs about 220 bytes a voxel at d_p = 2 "
        "(0.63 GB at 3 M, on top of the resident areas and pages of the map's state, which "
        "follow the sensor's surroundings, not the map: the whole pass peaked at 440 MB through "
        "15.7 M voxels of new street); a drive around a few blocks (2.6-2.8 M voxels "
        "in soak_build's 600 and 2,000 scans) stays one group, cast once, while a smaller budget "
        "would cast most of its scans once per group")
    chunk_samples: int = Field(
        500_000, ge=10_000,
        description="ray samples at once in benchmarks/check_free_space.py's numpy reference "
        "only; the build's compiled ray loop holds no samples, so it does not change a build",
    )
