"""PagedArray: pages written out and read back give the same state as one array in memory."""

import pickle

import numpy as np
import pytest

from staticmap.integrator.pages import PagedArray


def test_paged_array_matches_a_plain_array_through_spills_and_revisits(tmp_path):
    rng = np.random.default_rng(3)
    paged = PagedArray(np.int32, tmp_path, "count", idle_ticks=2, resident_pages=3, page_bits=4)
    mask = PagedArray(np.uint8, tmp_path, "mask", idle_ticks=2, resident_pages=3, page_bits=4)
    plain, plain_mask = np.zeros(0, np.int32), np.zeros(0, np.uint8)
    for step in range(300):
        size = len(plain) + int(rng.integers(0, 6))
        paged.resize(size), mask.resize(size)
        plain, plain_mask = np.r_[plain, np.zeros(size - len(plain), np.int32)], np.r_[
            plain_mask, np.zeros(size - len(plain_mask), np.uint8)]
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
