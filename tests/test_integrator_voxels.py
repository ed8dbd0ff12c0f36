"""VoxelIndex with its delta merged in place: the ids of a plain sorted index, any insert order."""

import pickle

import numpy as np
import pytest

from staticmap.integrator.voxels import VoxelIndex


class _PlainIndex:
    """The former index: np.insert into sorted arrays on every insert (the reference)."""

    def __init__(self):
        self.keys, self.ids = np.empty(0, np.int64), np.empty(0, np.int64)

    def insert(self, keys):
        unique, inverse = np.unique(keys, return_inverse=True)
        positions = np.searchsorted(self.keys, unique)
        found = positions < len(self.keys)
        found[found] = self.keys[positions[found]] == unique[found]
        ids = np.empty(len(unique), np.int64)
        ids[found] = self.ids[positions[found]]
        ids[~found] = np.arange(len(self.keys), len(self.keys) + int((~found).sum()))
        self.keys = np.insert(self.keys, positions[~found], unique[~found])
        self.ids = np.insert(self.ids, positions[~found], ids[~found])
        return ids[inverse.reshape(-1)]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_delta_index_gives_the_plain_index_ids(monkeypatch, seed):
    monkeypatch.setattr(VoxelIndex, "MIN_DELTA", 50)  # many merges on a small index
    monkeypatch.setattr(VoxelIndex, "MERGE_CHUNK", 64)  # many chunks per merge
    rng = np.random.default_rng(seed)
    index, plain = VoxelIndex(), _PlainIndex()
    for step in range(300):
        span = int(rng.integers(10, 5000))
        keys = rng.integers(-span, span, int(rng.integers(0, 400))) * int(rng.integers(1, 9))
        np.testing.assert_array_equal(index.insert(keys), plain.insert(keys))
        assert len(index) == len(plain.keys)
        if step % 37 == 0:
            probe = rng.integers(-6000, 6000, 500)
            expected = np.full(500, -1)
            at = np.searchsorted(plain.keys, probe).clip(0, max(len(plain.keys) - 1, 0))
            hit = plain.keys[at] == probe
            expected[hit] = plain.ids[at[hit]]
            np.testing.assert_array_equal(index.lookup(probe), expected)
            by_id = np.empty(len(plain.keys), np.int64)
            by_id[plain.ids] = plain.keys
            np.testing.assert_array_equal(index.keys_by_id(), by_id)
        if step == 150:  # a pickled copy (the free-space setup) goes on the same
            index = pickle.loads(pickle.dumps(index))
    keys, ids = index.sorted_keys()
    np.testing.assert_array_equal(keys, plain.keys)
    np.testing.assert_array_equal(ids, plain.ids)
    more = np.arange(10**6, 10**6 + 300)  # a view from sorted_keys is alive: grows by a copy
    np.testing.assert_array_equal(index.insert(more), plain.insert(more))
    np.testing.assert_array_equal(keys, plain.keys[: len(keys)])


@pytest.mark.parametrize("radius", [1, 2])
def test_dilate_in_slabs_gives_the_whole_dilation(monkeypatch, radius):
    from staticmap.integrator import freespace
    from staticmap.integrator.keys import pack

    rng = np.random.default_rng(radius)
    # clusters of voxels along x (some x planes with many keys, gaps wider than 2r between)
    coordinates = np.concatenate(
        [
            rng.integers(-40, 40, (3000, 3)),
            np.c_[np.full(500, 7), rng.integers(-30, 30, (500, 2))],
            rng.integers(200, 260, (800, 3)),
        ]
    )
    keys = pack(coordinates)
    whole = freespace._dilate(np.unique(keys), radius)
    monkeypatch.setattr(freespace, "DILATE_CHUNK", 97)
    np.testing.assert_array_equal(freespace.dilate(keys, radius), whole)
