"""The build's streamed scoring (static map grouped by voxels) gives score_map's counts over
every point, also where many pairs lie near the tolerance."""

import numpy as np
import pytest

from staticmap.build.scoring import scan_truth, score_streamed
from staticmap.integrator import IntegratorConfig, VoxelMapIntegrator
from staticmap.integrator.result import map_sizes, static_points
from staticmap.metrics import score_map


def crowded_scans(frames=5, seed=0):
    """Points on a 3 cm lattice (many pairs near the 5 cm tolerance), random moving flags."""
    rng = np.random.default_rng(seed)
    for _ in range(frames):
        points = (rng.integers(0, 40, (4000, 3)) * 0.03 + rng.normal(0, 0.004, (4000, 3)))
        yield points.astype(np.float32), rng.random(4000) < 0.2, rng.normal(0, 2, 4000)


@pytest.mark.parametrize("voxel_size,cap", [(0.1, 3), (0.1, 12), (0.1, 0)])
def test_streamed_scores_equal_score_map_over_every_point(tmp_path, voxel_size, cap):
    config = IntegratorConfig(voxel_size=voxel_size, max_points_per_voxel=cap,
                              use_free_space=False)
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
    from staticmap.build.scoring import _in_threads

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
