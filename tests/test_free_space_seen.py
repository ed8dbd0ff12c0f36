"""The per-scan free-space path from the block-table states (``integrator.seen``) counts exactly
what the former path of sorted keys, dilated hits and searches counted: the same tallies, the
same occupied voxels for the guard and the same guard counts, on synthetic and real scans."""

import sys
from pathlib import Path

import numpy as np
import pytest
from real_data import require_kitti360

from staticmap.integrator import IntegratorConfig
from staticmap.integrator.blocks import BlockSet
from staticmap.integrator.freespace import FreeSpace, dilate
from staticmap.integrator.guard import PersistenceGuard
from staticmap.integrator.keys import pack, unpack_axes, voxel_keys
from staticmap.integrator.rays import SEEN, TRACKED
from staticmap.integrator.seen import clear_near
from staticmap.integrator.voxels import lookup_sorted

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from bench_free_space_cast import (  # noqa: E402
    ReferenceFreeSpace,
    reference_add_free,
    reference_add_scan,
)


# the dense grid and the sorted block keys; rows of two words (blocks of 16 voxels a side)
@pytest.mark.parametrize("max_cells,bits", [(1 << 27, 3), (1, 3), (1 << 27, 4)])
def test_clearing_near_hits_equals_the_dilated_hit_filter(max_cells, bits):
    rng = np.random.default_rng(7)
    tracked = np.unique(pack(rng.integers(-30, 30, (20000, 3))))  # across zero and many blocks
    blocks = BlockSet(tracked, bits=bits, max_cells=max_cells)
    for radius in (0, 1, 2):
        state = blocks.table.view(np.uint8) * np.uint8(TRACKED)
        seen = tracked[rng.random(len(tracked)) < 0.5]
        state[blocks.slots(*unpack_axes(seen))] = SEEN
        hits = pack(rng.integers(-36, 36, (3000, 3)))  # some outside the tracked box
        hits = np.r_[hits, hits[:500]]  # repeated hits
        clear_near(hits, radius, blocks, state)
        expected = seen[lookup_sorted(dilate(hits, radius), seen) < 0]
        left = np.sort(blocks.slot_keys(np.flatnonzero(state == SEEN)))
        assert 0 < len(expected) < len(seen)
        np.testing.assert_array_equal(left, expected)
        assert ((state == SEEN) | (state == blocks.table)).all()  # nothing else changed
    with pytest.raises(ValueError):
        clear_near(hits, 1, BlockSet(tracked, bits=2), state)


def test_word_starts_give_each_slot_its_key_index():
    rng = np.random.default_rng(2)
    keys = np.unique(pack(rng.integers(-20, 20, (8000, 3))))
    blocks = BlockSet(keys, word_starts=True)
    slots = blocks.slots(*unpack_axes(keys))
    table = blocks.table.view(np.uint8)
    before = np.array([table[s & ~7 : s].sum() for s in slots])  # keys before it in its word
    np.testing.assert_array_equal(blocks.word_starts[slots >> 3] + before, np.arange(len(keys)))
    with pytest.raises(ValueError):
        BlockSet(keys, bits=2, word_starts=True)


def test_scans_count_as_the_former_path_counted_on_real_scans(tmp_path):
    from staticmap.datasets import open_sequence

    sequence = open_sequence(require_kitti360())
    config = IntegratorConfig(pose_error=2)
    scans = [sequence[k].points.astype(np.float32) for k in (0, 3, 6)]  # sensor frame: a
    origins = [np.zeros(3)] * len(scans)  # parked sensor's view of the street
    hits = [voxel_keys(points, config.voxel_size) for points in scans]
    occupied = np.unique(np.concatenate(hits))
    occupied = occupied[: len(occupied) * 2 // 3]  # a group: not every hit is occupied
    old, new = ReferenceFreeSpace(occupied, config), FreeSpace(occupied, config)
    guards = []
    for name in ("old", "new"):
        guard = PersistenceGuard(config.guard, tmp_path / name)
        for k, (origin, points) in enumerate(zip(origins, scans)):
            guard.add_scan(points, origin, 0.1 * k)
        guard.clear_free()
        guards.append(guard)
    for k, (origin, points, hit) in enumerate(zip(origins, scans, hits)):
        held_out = k == 1
        seen = reference_add_scan(old, origin, points, hit, held_out)
        before = (new.held_out_scans if held_out else new.free_scans).copy()
        found = new.add_scan(origin, points, hit, held_out)
        after = new.held_out_scans if held_out else new.free_scans
        np.testing.assert_array_equal(
            np.flatnonzero(after - before), np.searchsorted(new.tracked, seen)
        )
        np.testing.assert_array_equal(np.sort(found), seen[lookup_sorted(occupied, seen) >= 0])
        assert len(seen) > 10000 and len(found) > 1000
        reference_add_free(guards[0], points, np.sort(found), config.voxel_size)
        guards[1].add_free(points, found, config.voxel_size)
    np.testing.assert_array_equal(old.free_scans, new.free_scans)
    np.testing.assert_array_equal(old.held_out_scans, new.held_out_scans)
    assert guards[0].free_scans.sum() > 100
    np.testing.assert_array_equal(guards[0].free_scans, guards[1].free_scans)


def test_compiled_rays_equal_numpys_bit_for_bit():
    from staticmap.datasets import open_sequence
    from staticmap.integrator.rays import compiled_rays, rays_of

    rng = np.random.default_rng(4)
    points = [
        sequence_points.astype(np.float32)
        for sequence_points in (open_sequence(require_kitti360())[k].points for k in (0, 17))
    ]
    points.append(rng.normal(size=(5000, 3)).astype(np.float32) * 40)
    points[-1][:10] = np.nan  # unusable rays, as numpy drops them
    for config in (
        IntegratorConfig(),
        IntegratorConfig(ray_stride=3, ray_step=0.6, sensor_noise=0.0, voxel_size=0.2),
    ):
        for scan in points:
            origin = np.array([1.3, -0.7, 1.9])
            expected, got = rays_of(origin, scan, config), compiled_rays(origin, scan, config)
            for a, b in zip(expected, got):
                assert a.dtype == b.dtype
                np.testing.assert_array_equal(a, b)
