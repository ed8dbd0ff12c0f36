"""PagedArray: pages written out and read back give the same state as one array in memory."""

import pickle

import numpy as np
import pytest

from staticmap.integrator.pages import PagedArray
from staticmap.integrator.residency import Residency


def test_paged_array_matches_a_plain_array_through_spills_and_revisits(tmp_path):
    rng = np.random.default_rng(3)
    paged = PagedArray(np.int32, tmp_path, "count", idle_ticks=2, resident_pages=3, page_bits=4)
    mask = PagedArray(np.uint8, tmp_path, "mask", idle_ticks=2, resident_pages=3, page_bits=4)
    plain, plain_mask = np.zeros(0, np.int32), np.zeros(0, np.uint8)
    for step in range(300):
        size = len(plain) + int(rng.integers(0, 6))
        paged.resize(size), mask.resize(size)
        plain, plain_mask = (
            np.r_[plain, np.zeros(size - len(plain), np.int32)],
            np.r_[plain_mask, np.zeros(size - len(plain_mask), np.uint8)],
        )
        if not size:
            continue
        # mostly recent ids, sometimes old ones (a revisit)
        low = 0 if step % 7 == 0 else max(0, size - 20)
        ids = rng.integers(low, size, int(rng.integers(1, 12)))
        values = rng.integers(1, 5, len(ids)).astype(np.int32)
        paged.add_at(ids, values)
        np.add.at(plain, ids, values)
        bits = (1 << rng.integers(0, 8, len(ids))).astype(np.uint8)
        mask.or_at(ids, bits)
        np.bitwise_or.at(plain_mask, ids, bits)
        unique = np.unique(ids)
        if step % 5 == 0:
            paged.scatter(unique, 7)
            plain[unique] = 7
        assert np.array_equal(paged.gather(ids), plain[ids])
        paged.advance(), mask.advance()
    assert paged.spilled > 0 and paged.loaded > 0  # the tiny budget made it page
    assert paged.resident <= 3 and mask.resident <= 3
    assert np.array_equal(paged.to_array(), plain)
    assert np.array_equal(mask.to_array(), plain_mask)
    assert paged.sum() == int(plain.sum())


def test_a_pickled_copy_reads_the_flushed_pages_and_never_writes(tmp_path):
    paged = PagedArray(np.int64, tmp_path, "keys", resident_pages=2, page_bits=3)
    paged.resize(50)
    paged.scatter(np.arange(50), np.arange(50) * 10)
    with pytest.raises(RuntimeError, match="flush"):
        pickle.dumps(paged)
    paged.flush()
    copy = pickle.loads(pickle.dumps(paged))
    assert np.array_equal(copy.gather(np.arange(49, -1, -1)), np.arange(49, -1, -1) * 10)
    with pytest.raises(RuntimeError, match="read-only"):
        copy.scatter(np.array([1]), 3)
    with pytest.raises(IndexError, match="keys"):
        paged.gather(np.array([50]))


def test_area_index_gives_one_index_ids_through_spills_and_revisits(tmp_path):
    from staticmap.integrator.areas import AreaIndex
    from staticmap.integrator.keys import pack
    from staticmap.integrator.voxels import VoxelIndex

    rng = np.random.default_rng(5)
    areas = AreaIndex(tmp_path, "voxels", area_bits=3, idle_ticks=2, resident_areas=4)
    one = VoxelIndex()
    for step in range(200):
        # a drive along x (new areas) with now and then a look back (old areas)
        centre = step if step % 9 else int(rng.integers(0, step + 1))
        coordinates = rng.integers(-6, 7, (int(rng.integers(0, 60)), 3)) + [centre, 0, 0]
        keys = pack(coordinates)
        np.testing.assert_array_equal(areas.insert(keys), one.insert(keys))
        probe = pack(rng.integers(-10, step + 10, (40, 3)))
        np.testing.assert_array_equal(areas.lookup(probe), one.lookup(probe))
        areas.advance()
        if step == 120:  # a flushed, pickled copy reads the same from the folder
            areas.flush()
            copy = pickle.loads(pickle.dumps(areas))
            np.testing.assert_array_equal(copy.lookup(probe), one.lookup(probe))
            with pytest.raises(RuntimeError, match="read-only"):
                copy.insert(probe)
    assert areas.spilled > 0 and areas.loaded > 0 and len(areas._areas) <= 4
    wide = pack(np.c_[rng.integers(-(10**5), 10**5, (300, 2)), np.zeros(300, int)])  # int64 sort
    np.testing.assert_array_equal(areas.insert(wide), one.insert(wide))
    assert len(areas) == len(one)
    for mine, theirs in zip(areas.sorted_keys(), one.sorted_keys()):
        np.testing.assert_array_equal(mine, theirs)
    np.testing.assert_array_equal(areas.keys_by_id(), one.keys_by_id())


class _Boxes(Residency):
    """The smallest user of the policy: one int a unit, saved to a text file."""

    def __init__(self, folder, limit):
        self._init_residency(folder, "boxes", idle_ticks=2, limit=limit)
        self.held: dict[int, int] = {}

    def use(self, units, value=None):
        self._begin(units)
        if value is not None:
            self._changed(units)
        for unit in units:
            if unit not in self.held:
                self._make_room(1)
                path = self.folder / f"{unit}.txt"
                self.held[unit] = int(path.read_text()) if unit in self._on_disk else 0
            if value is not None:
                self.held[unit] = value
        return [self.held[u] for u in units]

    def _resident_units(self):
        return list(self.held)

    def _save(self, unit):
        (self.folder / f"{unit}.txt").write_text(str(self.held[unit]))

    def _evict(self, unit):
        del self.held[unit]

    def _without_units(self, state):
        state["held"] = {}


def test_residency_drops_the_least_recent_spares_the_running_operation_and_writes_only_changes(
    tmp_path,
):
    boxes = _Boxes(tmp_path, limit=2)
    boxes.use([1, 2], value=7)
    boxes.use([3, 4], value=9)  # one operation of two units: both stay although 1 and 2 go
    assert sorted(boxes.held) == [3, 4] and boxes.spilled == 2
    assert boxes.use([1]) == [7]  # read back; 3, the least recent, written to make room
    assert sorted(boxes.held) == [1, 4] and boxes.spilled == 3
    boxes.advance(), boxes.advance(), boxes.advance()  # idle: 4 is written, 1 was not changed
    assert boxes.held == {} and boxes.spilled == 4
    assert boxes.use([3, 4]) == [9, 9]


def test_a_pickled_residency_reads_from_disk_and_refuses_to_write(tmp_path):
    boxes = _Boxes(tmp_path, limit=4)
    boxes.use([1], value=5)
    with pytest.raises(RuntimeError, match="changed since the last flush"):
        pickle.dumps(boxes)
    boxes.flush()
    copy = pickle.loads(pickle.dumps(boxes))
    assert copy.held == {} and copy.use([1]) == [5]
    with pytest.raises(RuntimeError, match="read-only"):
        copy.use([1], value=6)
