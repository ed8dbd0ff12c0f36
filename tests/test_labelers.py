"""Labelers: log-odds fusion, sliding windows, oracle and none."""

import numpy as np
import pytest

from staticmap.errors import DataError
from staticmap.labelers import (
    LabelerConfig,
    LabelerProtocol,
    LogOddsFusion,
    logit,
    make_labeler,
    probability,
)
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
        indices = [scan.index for scan in window_scans]
        assert indices == sorted(indices, reverse=True)  # newest first, as mambamos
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


def test_mambamos_with_a_missing_weights_file_names_it():
    with pytest.raises(DataError, match="no such"):
        make_labeler(LabelerConfig(name="mambamos", weights="/nonexistent/weights.pt"))


def test_mambamos_labeler_runs_weights_over_sliding_windows(tmp_path):
    import torch

    from mambamos.checkpoint import save_checkpoint
    from mambamos.model import MambaMOS
    from mambamos.presets import preset

    torch.manual_seed(0)
    save_checkpoint(MambaMOS(preset("cpu", num_scans=2)).eval(), tmp_path / "w.pt")
    labeler = make_labeler(
        LabelerConfig(name="mambamos", weights=tmp_path / "w.pt", window=2, stride=1)
    )
    rng = np.random.default_rng(0)
    posed = []
    for k in range(3):
        pose = np.eye(4)
        pose[0, 3] = 0.5 * k
        points = rng.uniform(-3, 3, (150 + 10 * k, 3))
        posed.append((Scan(points=points, index=k, intensity=rng.uniform(0, 1, len(points))), pose))
    calls = []
    original = labeler.predict
    labeler.predict = lambda window, poses: calls.append(len(window)) or original(window, poses)
    out = list(labeler.label(iter(posed)))
    assert calls == [1, 2, 2]
    assert [scan.index for scan, _ in out] == [0, 1, 2]
    for (_scan, log_odds), k in zip(out, range(3)):
        assert log_odds.shape == (150 + 10 * k,) and np.isfinite(log_odds).all()


def _window_calls(count, window, stride):
    """(scan indices of every predicted window, fused output) of sliding_window_labels."""
    windows = []

    def predict(window_scans, poses):
        windows.append([scan.index for scan in window_scans][::-1])  # oldest first, as the buffer
        # A prediction that depends on the scan and on the window's end, as a network's would.
        return [
            np.full(len(s), 0.2 + 0.05 * (s.index % 7) + 0.01 * len(window_scans))
            for s in window_scans
        ]

    out = list(sliding_window_labels(scans(count), window=window, predict=predict, stride=stride))
    return windows, out


def test_stride_one_predicts_every_window_as_before():
    windows, out = _window_calls(7, 3, 1)
    assert [w[-1] for w in windows] == list(range(7))
    reference = {}
    for k in range(7):  # today's rule: the window ending at every scan, fused by sums
        members = list(range(max(0, k - 2), k + 1))
        for m in members:
            p = 0.2 + 0.05 * (m % 7) + 0.01 * len(members)
            reference[m] = reference.get(m, 0.0) + float(logit(np.array([p]))[0])
    assert [scan.index for scan, _ in out] == list(range(7))
    for scan, log_odds in out:
        np.testing.assert_allclose(log_odds, reference[scan.index], rtol=1e-5)


@pytest.mark.parametrize(
    "count,window,stride", [(10, 4, 2), (11, 4, 3), (9, 8, 4), (5, 8, 4), (8, 4, 4), (3, 2, 2)]
)
def test_stride_predicts_every_kth_window_and_the_last_and_covers_every_scan(count, window, stride):
    windows, out = _window_calls(count, window, stride)
    ends = [w[-1] for w in windows]
    expected = sorted({t for t in range(count) if (t + 1) % stride == 0} | {count - 1})
    assert ends == expected
    assert [scan.index for scan, _ in out] == list(range(count))
    seen = {k: sum(k in w for w in windows) for k in range(count)}
    assert min(seen.values()) >= 1
    # Away from the ends a scan is in F/k windows (rounded either way).
    for k in range(window, count - window):
        assert window // stride <= seen[k] <= -(-window // stride)


def test_stride_larger_than_the_window_is_refused():
    with pytest.raises(ValueError, match="stride 5"):
        list(sliding_window_labels(scans(3), window=4, predict=lambda s, p: [], stride=5))


def test_mambamos_on_a_device_torch_does_not_have_names_the_setting(tmp_path):
    import torch

    from mambamos.checkpoint import save_checkpoint
    from mambamos.model import MambaMOS
    from mambamos.presets import preset

    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA: the error path needs a machine without it")
    save_checkpoint(MambaMOS(preset("cpu", num_scans=2)).eval(), tmp_path / "w.pt")
    with pytest.raises(DataError, match="labeler.device 'cuda'"):
        make_labeler(LabelerConfig(name="mambamos", weights=tmp_path / "w.pt", device="cuda"))
    auto = make_labeler(LabelerConfig(name="mambamos", weights=tmp_path / "w.pt", device="auto"))
    assert next(auto.model.parameters()).device.type == "cpu"
