"""Labelers: log-odds fusion, sliding windows, oracle and none."""

import numpy as np
import pytest

from staticmap.errors import DataError
from staticmap.labelers import LabelerConfig, LabelerProtocol, LogOddsFusion, logit, make_labeler, probability
from staticmap.labelers.window import sliding_window_labels
from staticmap.scan import Scan


def scans(count=5, points=4, labels=True):
    for k in range(count):
        lab = np.array([251, 40, 9, 252][:points], np.uint32) if labels else None
        yield Scan(points=np.ones((points, 3)) * k, index=k, labels=lab), np.eye(4)


def test_fusion_sums_log_odds_with_a_half_prior():
    fusion = LogOddsFusion()
    fusion.add(3, np.array([0.9, 0.2]))
    fusion.add(3, np.array([0.8, 0.4]))
    expected = logit(np.array([0.9, 0.2])) + logit(np.array([0.8, 0.4]))
    assert fusion.count(3) == 2
    np.testing.assert_allclose(fusion.pop(3), expected, rtol=1e-5)
    assert len(fusion) == 0
    np.testing.assert_allclose(probability(logit(np.array([0.3]))), [0.3], rtol=1e-5)


def test_fusion_rejects_a_prediction_of_the_wrong_size():
    fusion = LogOddsFusion()
    fusion.add(0, np.zeros(3) + 0.5)
    with pytest.raises(ValueError, match="3 points"):
        fusion.add(0, np.zeros(2) + 0.5)


def test_every_scan_is_predicted_in_up_to_F_windows_and_yielded_once_in_order():
    calls = {}

    def predict(window_scans, poses):
        assert len(poses) == len(window_scans) <= 3
        for scan in window_scans:
            calls[scan.index] = calls.get(scan.index, 0) + 1
        return [np.full(len(s), 0.7) for s in window_scans]

    out = list(sliding_window_labels(scans(6), window=3, predict=predict))
    assert [scan.index for scan, _ in out] == list(range(6))
    assert calls == {0: 3, 1: 3, 2: 3, 3: 3, 4: 2, 5: 1}
    one = float(logit(np.array([0.7]))[0])
    for scan, log_odds in out:
        np.testing.assert_allclose(log_odds, calls[scan.index] * one, rtol=1e-5)


def test_oracle_marks_moving_labels_and_none_marks_nothing():
    oracle = make_labeler(LabelerConfig(name="oracle"))
    none = make_labeler(LabelerConfig(name="none"))
    assert isinstance(oracle, LabelerProtocol) and isinstance(none, LabelerProtocol)
    for _scan, log_odds in oracle.label(scans(2)):
        assert list(log_odds > 0) == [True, False, False, True]
    for _scan, log_odds in none.label(scans(2)):
        assert (log_odds < -5).all()


def test_oracle_without_labels_names_the_frame():
    oracle = make_labeler(LabelerConfig(name="oracle"))
    with pytest.raises(DataError, match="frame 0"):
        list(oracle.label(scans(2, labels=False)))


def test_mambamos_labeler_explains_what_is_missing():
    try:
        import mambamos.predict  # noqa: F401
    except ImportError:
        with pytest.raises(NotImplementedError, match="issue 5"):
            make_labeler(LabelerConfig(name="mambamos"))
    else:
        pytest.skip("mambamos.predict exists; the labeler is wired")
