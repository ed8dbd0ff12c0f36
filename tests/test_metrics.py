"""SA / DA / AA / HA exactly as the DynamicMap benchmark computes them."""

import numpy as np
import pytest

from staticmap.metrics import TOLERANCE, score_map


def test_scores_count_ground_truth_points_by_their_nearest_output_point():
    gt = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0], [3, 0, 0], [4, 0, 0]], np.float32)
    dynamic = np.array([False, False, False, True, True])
    # kept: statics 0, 1 (within 0.04 m) and dynamic 3; static 2 is 0.06 m off: removed.
    output = np.array([[0.04, 0, 0], [1, 0.03, 0], [2.06, 0, 0], [3, 0, 0]], np.float32)
    scores = score_map(output, [(gt[:2], dynamic[:2]), (gt[2:], dynamic[2:])])
    assert (scores.static_points, scores.dynamic_points) == (3, 2)
    assert (scores.static_kept, scores.dynamic_removed) == (2, 1)
    assert scores.SA == pytest.approx(200 / 3) and scores.DA == pytest.approx(50)
    assert scores.AA == pytest.approx(np.sqrt(200 / 3 * 50))
    assert scores.HA == pytest.approx(2 * (200 / 3) * 50 / (200 / 3 + 50))
    assert (scores.ghosts_before, scores.ghosts_after) == (2, 1)
    assert TOLERANCE == 0.05


def test_an_empty_output_removes_everything():
    gt = np.zeros((4, 3), np.float32)
    scores = score_map(np.empty((0, 3), np.float32), [(gt, np.array([0, 0, 1, 1], bool))])
    assert scores.SA == 0 and scores.DA == 100 and scores.ghosts_after == 0
