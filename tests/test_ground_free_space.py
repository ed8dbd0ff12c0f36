"""Ground-safe free space: ground voxels cleared only from below, the grazing rays' end tolerance,
MOS needing more evidence on ground points, and the segmenter (build.ground)."""

import numpy as np
import pytest
from real_data import require_nuscenes

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.integrator.blocks import BlockSet
from staticmap.integrator.keys import voxel_keys
from staticmap.integrator.rays import GROUND, SEEN, TRACKED, mark_free_space
from staticmap.integrator.seen import set_bit
from staticmap.integrator.tolerance import end_tolerance


def ground_row(z: float = 0.0) -> np.ndarray:
    """Points of a flat road along x at height z, 0.1 m apart."""
    x = np.arange(1.0, 30.0, 0.1)
    return np.c_[x, np.zeros_like(x), np.full_like(x, z)].astype(np.float32) + 0.05


def table(keys: np.ndarray, ground: np.ndarray) -> tuple[BlockSet, np.ndarray]:
    blocks = BlockSet(keys)
    state = blocks.table.view(np.uint8) * np.uint8(TRACKED)
    set_bit(ground, blocks, state, GROUND)
    return blocks, state


def test_a_grazing_ray_never_clears_a_ground_voxel():
    config = IntegratorConfig(sensor_noise=0.0)
    road = ground_row()
    keys = np.unique(voxel_keys(road, config.voxel_size))
    blocks, state = table(keys, keys)
    origin = np.array([0.05, 0.05, 0.3])  # a low sensor: its rays to the far road graze it
    far = np.array([[29.05, 0.05, 0.05]])
    assert len(mark_free_space(origin, far, config, blocks, state)) == 0
    plain, plain_state = BlockSet(keys), None
    plain_state = plain.table.view(np.uint8) * np.uint8(TRACKED)
    assert len(mark_free_space(origin, far, config, plain, plain_state)) > 0  # without the bit


def test_a_ray_that_ends_clearly_below_clears_the_ground_voxel_it_passes():
    config = IntegratorConfig(sensor_noise=0.0)
    roof = np.array([[5.05, 0.05, 1.05]], np.float32)  # "ground" of a car roof, say
    keys = np.unique(voxel_keys(roof, config.voxel_size))
    blocks, state = table(keys, keys)
    origin = np.array([0.05, 0.05, 2.0])
    below = np.array([[10.05, 0.05, 0.05]])  # the ray through the roof ends 1 m lower
    slots = mark_free_space(origin, below, config, blocks, state)
    assert len(slots) == 1 and state[slots[0]] & ~np.uint8(GROUND) == SEEN


def test_ground_rays_stop_band_over_sine_before_their_end():
    config = IntegratorConfig()
    origin = np.zeros(3)
    points = np.array([[20.0, 0.0, -2.0], [10.0, 0.0, 0.0], [2.0, 0.0, -2.0]])
    assert end_tolerance(points, origin, np.zeros(3, bool), config) is None
    extra = end_tolerance(points, origin, np.array([True, False, True]), config)
    depression = 2.0 / np.hypot(20.0, 2.0)
    assert extra[0] == pytest.approx(config.ground.band / depression)
    assert extra[1] == 0.0
    assert extra[2] == pytest.approx(config.ground.band / (2.0 / np.hypot(2.0, 2.0)))
    grown = config.model_copy(
        update={"ground": config.ground.model_copy(update={"range_growth": 0.01})}
    )
    assert end_tolerance(points, origin, None, grown)[1] == pytest.approx(0.1)
    level = end_tolerance(np.array([[30.0, 0.0, 0.0]]), origin, np.array([True]), config)
    assert level[0] == pytest.approx(config.ground.max_share * 30.0)


def test_mos_needs_more_evidence_on_ground_points(tmp_path):
    config = IntegratorConfig(use_free_space=False)
    integrator = VoxelMapIntegrator(config, tmp_path, mos_threshold=0.0)
    points = np.array(
        [[5.0, 0.0, 0.0], [5.0, 1.0, 0.0], [5.0, 2.0, 1.0], [5.0, 3.0, 0.0]], np.float32
    )
    log_odds = np.array([3.0, 9.0, 3.0, 3.0], np.float32)
    ground = np.array([True, True, False, False])
    integrator.add_scan(0, points, np.zeros(3), log_odds, ground=ground)
    # A second scan's ground point in the last voxel: MOS there needs the margin too.
    integrator.add_scan(
        1, points[3:] + 0.01, np.zeros(3), np.array([-5.0], np.float32), ground=np.array([True])
    )
    moving = next(integrator.labelled_chunks())[2]
    assert moving.tolist() == [False, True, True, False]


def test_patchwork_marks_the_simulated_road(simulated_scans):
    from mambamos.labels import semantic
    from staticmap.pipeline.ground import GroundConfig, GroundSegmenter, derived_ground

    scans = simulated_scans(3, 32, 1024)
    config = derived_ground(GroundConfig(), scans)
    assert 1.0 < config.sensor_height < 2.5
    segmenter = GroundSegmenter(config)
    for scan in scans:
        ground = segmenter(scan.points)
        road = np.isin(semantic(scan.labels), (40, 44, 48, 49, 60, 72))
        assert (road & ground).sum() / max(ground.sum(), 1) > 0.9
        assert (road & ground).sum() / road.sum() > 0.7


@pytest.mark.slow
def test_nuscenes_free_space_keeps_the_road(tmp_path):
    folder = require_nuscenes("nuscenes_0002")
    from staticmap.datasets import open_sequence
    from staticmap.io.kitti import read_label
    from staticmap.pipeline.build import build_static_map
    from staticmap.pipeline.config import BuildConfig

    settings = BuildConfig.model_validate(
        {
            "poses": {"source": "ground-truth"},
            "labeler": {"name": "none"},
            "output": {"picture": False},
        }
    )
    build_static_map(open_sequence(folder), settings, tmp_path / "out", progress=False)
    kept = total = 0
    for k in range(40):
        labels = read_label(tmp_path / "out" / "labels" / f"{k:06d}.label")
        classes = np.fromfile(folder / "lidarseg" / f"{k:06d}.lidarseg", np.uint8)
        road = np.isin(classes, (24, 25, 26, 27))
        total += int(road.sum())
        kept += int((road & (labels == 9)).sum())
    assert 1 - kept / total < 0.003  # 5.8 % before the ground was protected


def test_ground_under_an_object_is_not_ground():
    from staticmap.pipeline.ground import under_objects

    points = np.array(
        [
            [0.0, 0.0, -1.8],
            [0.05, 0.05, -1.2],  # a bumper above the first
            [3.0, 0.0, -1.8],
            [3.05, 0.0, -1.79],
        ],
        np.float32,
    )
    ground = np.array([True, False, True, True])
    assert under_objects(points, ground, 0.3).tolist() == [True, False, False, False]


def test_points_just_above_the_ground_count_as_ground_for_mos():
    from staticmap.pipeline.ground import near_ground

    points = np.array(
        [[0.2, 0.2, -1.8], [0.5, 0.5, -1.7], [0.6, 0.6, -1.2], [5.5, 5.5, -1.75]], np.float32
    )
    ground = np.array([True, False, False, False])
    assert near_ground(points, ground, 0.15).tolist() == [False, True, False, False]


def test_mos_margin_needs_ground_from_two_scans_where_the_road_is_seen_again(tmp_path):
    config = IntegratorConfig(use_free_space=False)
    integrator = VoxelMapIntegrator(config, tmp_path, mos_threshold=0.0)
    road = np.array([[5.0, float(y), 0.0] for y in range(6)], np.float32)
    for scan in range(3):  # the road found in three scans, a foot in one
        points = np.concatenate([road, [[9.0, 0.0, 0.0]]]).astype(np.float32)
        foot = scan == 0
        ground = np.r_[np.ones(6, bool), [foot]]
        log_odds = np.r_[np.full(6, 3.0), [3.0 if foot else -5.0]].astype(np.float32)
        integrator.add_scan(
            scan,
            points if foot else points[:6],
            np.zeros(3),
            log_odds if foot else log_odds[:6],
            ground=ground if foot else ground[:6],
        )
    moving = next(integrator.labelled_chunks())[2]
    assert not moving[:6].any() and moving[6]  # the road kept, the walker's foot removed
