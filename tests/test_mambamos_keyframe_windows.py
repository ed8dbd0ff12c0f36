"""Keyframe sequences (nuScenes' 2 Hz) train on windows at their own rate: never strided further."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from mambamos.training.dataset import keyframe_sequence
from mambamos.training.window_augment import WindowAugmentConfig, window_offsets


def test_keyframe_sequences_are_told_from_sweeps_by_their_time_step():
    assert keyframe_sequence(SimpleNamespace(timestamps=np.arange(40) * 0.5))
    assert not keyframe_sequence(SimpleNamespace(timestamps=np.arange(40) * 0.1))
    assert not keyframe_sequence(SimpleNamespace(timestamps=np.zeros(1)))


def test_windows_without_strides_are_consecutive():
    from dataclasses import replace

    config = replace(WindowAugmentConfig(stride=1.0, single=0.0, short=0.0), stride=0.0)
    rng = np.random.default_rng(0)
    for _ in range(50):
        assert window_offsets(rng, 8, config) == list(range(8))
