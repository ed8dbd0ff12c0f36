"""Voxel map integrator: keys, the hashed index, the per-voxel cap and free-space evidence."""

import numpy as np
import pytest

from staticmap.integrator import IntegratorConfig, VoxelIndex, VoxelMapIntegrator
from staticmap.integrator.keys import neighbour_offsets, pack, unpack, voxel_keys


def test_keys_round_trip_and_neighbours_are_constant_offsets():
    coords = np.array([[0, 0, 0], [-5, 7, -1000], [1000, -3, 2]])
    assert (unpack(pack(coords)) == coords).all()
    offsets = neighbour_offsets(1)
    assert len(offsets) == 27 and len(neighbour_offsets(1, include_centre=False)) == 26
    neighbours = unpack(pack(coords[1:2]) + offsets)
    assert (np.abs(neighbours - coords[1]).max(axis=1) <= 1).all()
    assert len({tuple(n) for n in neighbours}) == 27


def test_voxel_index_keeps_ids_stable_and_looks_up_missing_keys():
    index = VoxelIndex()
    first = index.insert(np.array([50, 10, 50, 30]))
    assert list(first) == [2, 0, 2, 1]  # new keys get the next ids in key order
    second = index.insert(np.array([30, 20, 10]))
    assert list(second) == [1, 3, 0] and len(index) == 4
    assert list(index.lookup(np.array([20, 99, 50]))) == [3, -1, 2]
    assert list(index.keys_by_id()) == [10, 30, 50, 20]


def wall_scene(frames=9):
    """A wall at x=10, ground at z=0 and a box moving 1 m per frame at x=5 (sensor at z=1.5)."""
    rng = np.random.default_rng(0)
    scenes = []
    for k in range(frames):
        origin = np.array([0.0, k * 1.0, 1.5])
        wall = np.c_[np.full(3000, 10.0), rng.uniform(-8, 16, 3000), rng.uniform(0, 4, 3000)]
        ground = np.c_[rng.uniform(1, 10, 3000), rng.uniform(-8, 16, 3000), np.zeros(3000)]
        box = np.c_[
            rng.uniform(4.7, 5.3, 300), rng.uniform(-0.3, 0.3, 300) + k, rng.uniform(0.3, 0.9, 300)
        ]
        points = np.concatenate([wall, ground, box]).astype(np.float32)
        moving = np.r_[np.zeros(6000, bool), np.ones(300, bool)]
        scenes.append((origin, points, moving))
    return scenes


def integrate(config, tmp_path, log_odds_for=None):
    integrator = VoxelMapIntegrator(config, tmp_path)
    for k, (origin, points, moving) in enumerate(wall_scene()):
        log_odds = (
            np.where(moving, 5.0, -5.0) if log_odds_for == "oracle" else np.full(len(points), -5.0)
        )
        integrator.add_scan(k, points, origin, log_odds.astype(np.float32), moving_gt=moving)
    if config.use_free_space:
        integrator.integrate_free_space()
    return integrator.result()


def test_free_space_removes_the_moving_box_and_keeps_the_wall_and_ground(tmp_path):
    result = integrate(IntegratorConfig(), tmp_path)
    static_lost = (result.moving & ~result.moving_gt).sum()
    dynamic_found = (result.moving & result.moving_gt).sum()
    assert static_lost <= 0.001 * (~result.moving_gt).sum()
    assert dynamic_found >= 0.85 * result.moving_gt.sum()
    assert (result.void == result.moving).all()  # no MOS evidence: only free-space conflicts


def test_grazing_rays_erase_the_ground_without_the_unknown_dilation(tmp_path):
    kept = integrate(IntegratorConfig(), tmp_path / "a")
    naive = integrate(IntegratorConfig(pose_error=0, sensor_noise=0.0), tmp_path / "b")
    lost = lambda r: (r.moving & ~r.moving_gt).sum()  # noqa: E731
    assert lost(naive) > 10 * max(lost(kept), 10)


def test_mos_evidence_alone_drops_exactly_the_labelled_points(tmp_path):
    result = integrate(IntegratorConfig(use_free_space=False), tmp_path, log_odds_for="oracle")
    assert (result.moving == result.moving_gt).all()
    assert not result.void.any()


def test_memory_follows_the_mapped_area_not_the_scan_count(tmp_path):
    config = IntegratorConfig(max_points_per_voxel=5, use_free_space=False)
    integrator = VoxelMapIntegrator(config, tmp_path)
    points = np.random.default_rng(1).uniform(0, 2, (4000, 3)).astype(np.float32)
    for k in range(6):
        integrator.add_scan(k, points, np.zeros(3), np.zeros(len(points), np.float32))
    voxels = len(integrator.index)
    assert voxels == len(np.unique(voxel_keys(points, 0.1)))
    assert integrator.cap.point_count.to_array().max() <= 5
    assert integrator.stored_points <= 5 * voxels < 6 * len(points)
    integrator.add_scan(6, points, np.zeros(3), np.zeros(len(points), np.float32))
    assert len(integrator.index) == voxels


def test_compare_counts_free_space_conflicts_without_labels(tmp_path):
    from staticmap.compare import compare_maps
    from staticmap.scan import Scan

    scenes = wall_scene()
    poses = np.tile(np.eye(4), (len(scenes), 1, 1))
    poses[:, :3, 3] = [origin for origin, _, _ in scenes]

    class Unlabelled:
        has_labels = False

        def __len__(self):
            return len(scenes)

        def __getitem__(self, k):
            return Scan(points=scenes[k][1] - scenes[k][0], index=k, pose=poses[k])

    raw = np.concatenate([points for _, points, _ in scenes])
    moving = np.concatenate([m for _, _, m in scenes])
    reports = compare_maps({"raw": raw, "clean": raw[~moving]}, Unlabelled(), poses)
    assert reports["clean"]["ghosts"] == 0
    assert reports["raw"]["ghosts"] >= 0.85 * moving.sum()
    assert reports["raw"]["ghost_source"].startswith("free-space")


@pytest.mark.parametrize("chunk_keys", [1 << 20, 7])  # keys built in one part and in many
def test_block_set_answers_membership_like_a_search_of_the_sorted_keys(chunk_keys, monkeypatch):
    from staticmap.integrator.blocks import BlockSet
    from staticmap.integrator.voxels import lookup_sorted

    monkeypatch.setattr(BlockSet, "CHUNK_KEYS", chunk_keys)
    rng = np.random.default_rng(3)
    keys = np.unique(pack(rng.integers(-40, 40, (3000, 3))))
    queries = rng.integers(-60, 60, (20000, 3)).astype(np.int32)  # many outside the box
    expected = lookup_sorted(keys, pack(queries)) >= 0
    for max_cells in (1 << 27, 1):  # the dense grid and the sorted block keys
        blocks = BlockSet(keys, max_cells=max_cells)
        assert blocks.dense == (max_cells > 1)
        assert (blocks.contains(*queries.T) == expected).all()
        inside = queries[expected]  # slots and back: the keys
        assert (blocks.slot_keys(blocks.slots(*inside.T)) == pack(inside)).all()
    assert not BlockSet(np.empty(0, np.int64)).contains(*queries.T).any()


def every_sample_key(origin, points, config):
    """Keys of every free-space sample of a scan, in numpy (float32 as the kernel rounds)."""
    from staticmap.integrator.rays import rays_of

    origin_voxels, unit, counts, _ends = rays_of(origin, points, config)
    ray = np.repeat(np.arange(len(counts)), counts)
    sample = np.arange(len(ray)) - np.repeat(np.cumsum(counts) - counts, counts)
    t = (sample.astype(np.float32) + np.float32(0.5)) * np.float32(config.ray_step)
    axes = [np.floor(origin_voxels[a] + unit[ray, a] * t).astype(np.int64) for a in range(3)]
    return pack(np.stack(axes, axis=1))


@pytest.mark.parametrize("max_cells", [1 << 27, 1])  # the dense grid and the sorted block keys
def test_ray_kernel_marks_exactly_the_tracked_voxels_of_every_sample(max_cells):
    """The compiled loop marks what looking every sample up in the sorted keys finds."""
    from staticmap.integrator.blocks import BlockSet
    from staticmap.integrator.freespace import dilate
    from staticmap.integrator.rays import SEEN, TRACKED, mark_free_space

    scenes = wall_scene(frames=3)
    for config in (IntegratorConfig(), IntegratorConfig(ray_step=0.6, sensor_noise=0.0)):
        hits = [voxel_keys(points, config.voxel_size) for _, points, _ in scenes]
        tracked = dilate(np.concatenate(hits), 1)
        blocks = BlockSet(tracked, max_cells=max_cells)
        assert blocks.dense == (max_cells > 1)
        state = blocks.table.view(np.uint8) * np.uint8(TRACKED)
        for origin, points, _ in scenes:
            expected = np.unique(every_sample_key(origin, points, config))
            expected = expected[np.isin(expected, tracked)]
            slots = mark_free_space(origin, points, config, blocks, state)
            assert len(expected) > 100
            np.testing.assert_array_equal(np.sort(blocks.slot_keys(slots)), expected)
            assert (state[slots] == SEEN).all() and (state == SEEN).sum() == len(slots)
            state[slots] = TRACKED
        assert (state == blocks.table.view(np.uint8)).all()  # untracked slots never written


def test_ray_kernel_floors_below_zero_and_across_blocks():
    """Rays through negative coordinates and many blocks: floor, not truncation."""
    from staticmap.integrator.blocks import BlockSet
    from staticmap.integrator.rays import TRACKED, mark_free_space

    config = IntegratorConfig(sensor_noise=0.0)
    rng = np.random.default_rng(5)
    origin = np.array([-0.35, -0.05, 0.25])
    points = origin + rng.normal(size=(300, 3)) * 3.0
    every = np.unique(every_sample_key(origin, points, config))
    tracked = every[::3]  # a third of the sampled voxels, spread over many blocks
    blocks = BlockSet(tracked)
    state = blocks.table.view(np.uint8) * np.uint8(TRACKED)
    slots = mark_free_space(origin, points, config, blocks, state)
    np.testing.assert_array_equal(np.sort(blocks.slot_keys(slots)), tracked)
    assert (unpack(tracked) < 0).any()
