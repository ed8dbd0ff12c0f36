"""The build's streamed scoring (static map grouped by voxels) gives score_map's counts over
every point, also where many pairs lie near the tolerance."""

import numpy as np
import pytest

from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.integrator.result import map_sizes, static_points
from staticmap.metrics import score_map
from staticmap.pipeline.scoring import scan_truth, score_streamed


def crowded_scans(frames=5, seed=0):
    """Points on a 3 cm lattice (many pairs near the 5 cm tolerance), random moving flags."""
    rng = np.random.default_rng(seed)
    for _ in range(frames):
        points = rng.integers(0, 40, (4000, 3)) * 0.03 + rng.normal(0, 0.004, (4000, 3))
        yield points.astype(np.float32), rng.random(4000) < 0.2, rng.normal(0, 2, 4000)


@pytest.mark.parametrize("voxel_size,cap", [(0.1, 3), (0.1, 12), (0.1, 0)])
def test_streamed_scores_equal_score_map_over_every_point(tmp_path, voxel_size, cap):
    config = IntegratorConfig(voxel_size=voxel_size, max_points_per_voxel=cap, use_free_space=False)
    integrator = VoxelMapIntegrator(config, tmp_path)
    for k, (points, moving, log_odds) in enumerate(crowded_scans()):
        integrator.add_scan(k, points, np.zeros(3), log_odds.astype(np.float32), moving_gt=moving)
    result = integrator.streamed()
    raw, static = map_sizes(result)
    assert 0 < static < raw
    labelled = {0, 2, 3}  # labels on some frames only
    chunks = [(d["points"], d["moving_gt"]) for i, d in integrator.scan_data() if i in labelled]
    expected = score_map(static_points(result), chunks)
    assert score_streamed(result, integrator.index, voxel_size, chunks) == expected
    assert expected.static_kept < expected.static_points  # some static points were lost
    assert expected.dynamic_removed > 0


@pytest.mark.parametrize("cap", [3, 0])
def test_scan_truth_skips_the_map_own_points_with_the_same_scores(tmp_path, cap):
    """The build's ground truth flags the points the static map holds themselves; scoring
    with those flags (no look-up for them) gives score_map's counts."""
    config = IntegratorConfig(voxel_size=0.1, max_points_per_voxel=cap, use_free_space=False)
    integrator = VoxelMapIntegrator(config, tmp_path)
    for k, (points, moving, log_odds) in enumerate(crowded_scans(seed=1)):
        integrator.add_scan(k, points, np.zeros(3), log_odds.astype(np.float32), moving_gt=moving)
    result = integrator.streamed()
    labelled = {0, 1, 4}
    truth = list(scan_truth(integrator, labelled))
    assert len(truth) == 3
    # The flagged points are exactly the labelled scans' share of the static map.
    static_by_scan = [int(chunk.static.sum()) for chunk in result.chunks()]
    assert [int(in_map.sum()) for _, _, in_map in truth] == [static_by_scan[k] for k in (0, 1, 4)]
    expected = score_map(static_points(result), [chunk[:2] for chunk in truth])
    assert score_streamed(result, integrator.index, 0.1, truth) == expected
    assert expected.dynamic_removed > 0 and expected.static_kept < expected.static_points


def test_chunks_scored_on_threads_come_back_in_order_with_few_in_flight():
    from staticmap.pipeline.scoring import _in_threads

    pulled = []

    def items():
        for k in range(20):
            pulled.append(k)
            yield k

    results = []
    for value in _in_threads(lambda k: k * k, items(), threads=2):
        results.append(value)
        assert len(pulled) - len(results) <= 4  # at most twice the threads ahead
    assert results == [k * k for k in range(20)]


def border_scans(frames=4, seed=2, area_voxels=4, voxel_size=0.1):
    """Points crowded around the borders of areas ``area_voxels`` voxels wide (within a few
    cm of them, on both sides), on a 3 cm lattice plus noise: many pairs across a border."""
    rng = np.random.default_rng(seed)
    width = area_voxels * voxel_size
    for _ in range(frames):
        borders = rng.integers(-3, 4, (3000, 2)) * width
        xy = borders + rng.normal(0, 0.04, (3000, 2))
        z = rng.integers(0, 10, 3000) * 0.03 + rng.normal(0, 0.004, 3000)
        points = np.column_stack([xy, z]).astype(np.float32)
        yield points, rng.random(3000) < 0.2, rng.normal(0, 2, 3000)


@pytest.mark.parametrize("area_bits,cap", [(1, 3), (2, 0), (2, 12), (9, 3)])
def test_scores_by_area_equal_score_map_across_area_borders(tmp_path, monkeypatch, area_bits, cap):
    """Areas of 2 and 4 voxels (many spill files, most points near a border, neighbours in
    the next area), queries read in batches of 97: the counts are score_map's, over every
    point and with the map's own points flagged; the spill folder is gone afterwards."""
    monkeypatch.setattr("staticmap.pipeline.scoring.QUERY_BATCH", 97)
    config = IntegratorConfig(voxel_size=0.1, max_points_per_voxel=cap, use_free_space=False)
    integrator = VoxelMapIntegrator(config, tmp_path / "map")
    for k, (points, moving, log_odds) in enumerate(border_scans(area_voxels=2**area_bits)):
        integrator.add_scan(k, points, np.zeros(3), log_odds.astype(np.float32), moving_gt=moving)
    result = integrator.streamed()
    labelled = {0, 1, 3}
    every = [(d["points"], d["moving_gt"]) for i, d in integrator.scan_data() if i in labelled]
    expected = score_map(static_points(result), every)
    work = tmp_path / "work"
    assert (
        score_streamed(result, integrator.index, 0.1, every, work_dir=work, area_bits=area_bits)
        == expected
    )
    truth = list(scan_truth(integrator, labelled))
    assert (
        score_streamed(result, integrator.index, 0.1, truth, work_dir=work, area_bits=area_bits)
        == expected
    )
    assert expected.dynamic_removed > 0 and 0 < expected.static_kept < expected.static_points
    assert list(work.iterdir()) == []  # the spill files went with their folder


def test_area_codes_give_the_halo_areas_of_points_near_a_border():
    from staticmap.pipeline.area_spill import area_codes

    # areas of 4 voxels (0.4 m); points inside (0.2), 1 voxel from the low x border (0.41),
    # at a corner (0.39, 0.39: 4 areas)
    points = np.array([[0.2, 0.2, 0], [0.41, 0.2, 0], [0.39, 0.39, 0]], np.float32)
    codes, rows = area_codes(points, 0.1, 2, margin=1)
    assert np.bincount(rows).tolist() == [1, 2, 4]
    assert len(set(codes[rows == 2].tolist())) == 4
    own, own_rows = area_codes(points, 0.1, 2)
    assert own_rows.tolist() == [0, 1, 2] and own[0] == own[2] != own[1]
    with pytest.raises(ValueError, match="margin"):
        area_codes(points, 0.1, 1, margin=3)


def test_area_spill_reads_an_area_back_in_parts(tmp_path):
    from staticmap.pipeline.area_spill import AreaSpill

    spill = AreaSpill(tmp_path / "spill", np.dtype([("value", "<i4")]))
    values = np.arange(10, dtype=np.int32)
    records = np.empty(10, spill.dtype)
    records["value"] = values
    spill.append(np.array([5, 3] * 5), records)
    spill.append(np.array([3]), records[:1])
    assert spill.codes() == [3, 5] and spill.count(3) == 6 and spill.count(9) == 0
    assert spill.read(5)["value"].tolist() == [0, 2, 4, 6, 8]  # in their order
    assert spill.read(3, 2, 3)["value"].tolist() == [5, 7, 9]
    assert spill.read(3, 5, 10)["value"].tolist() == [0] and len(spill.read(3, 6)) == 0
