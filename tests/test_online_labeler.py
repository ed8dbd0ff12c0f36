"""The mapper's stand-in for a network in its own process: the window from the checkpoint."""

from __future__ import annotations

import logging
import pickle
import sys

import pytest

from staticmap.labelers.config import LabelerConfig
from staticmap.pipeline.online_labeler import RemoteLabeler, saved_window


def test_the_window_comes_from_the_shipped_weights_without_torch(caplog):
    had_torch = "torch" in sys.modules
    assert saved_window(LabelerConfig(window=4)) == 4
    with caplog.at_level(logging.WARNING):
        assert saved_window(LabelerConfig(window=12)) == 8  # trained on 8 scans
    assert "trained on" in caplog.text
    assert had_torch or "torch" not in sys.modules


def test_a_checkpoint_without_stored_settings_says_nothing(tmp_path):
    path = tmp_path / "bare.pt"
    path.write_bytes(pickle.dumps({"weight": [1.0]}, protocol=2))  # an old bare pickle
    assert saved_window(LabelerConfig(weights=path)) is None


def test_the_stand_in_clamps_the_stride_and_never_predicts():
    labeler = RemoteLabeler(window=8, stride=12)
    assert (labeler.window, labeler.stride, labeler.name) == (8, 8, "mambamos")
    assert not labeler.needs_labels
    with pytest.raises(RuntimeError, match="process"):
        labeler.predict([], None)
