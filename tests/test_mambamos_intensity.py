"""Intensities reach the network in [0, 1] whatever the file stored (nuScenes in KITTI layout: 0-255)."""

from __future__ import annotations

import numpy as np

from mambamos.data import unit_intensity, window_to_point


def test_eight_and_sixteen_bit_intensities_are_scaled_to_unit_range():
    np.testing.assert_allclose(unit_intensity(np.array([0.0, 127.5, 255.0]), 3), [0.0, 0.5, 1.0])
    np.testing.assert_allclose(unit_intensity(np.array([0.0, 65535.0]), 2), [0.0, 1.0])
    np.testing.assert_allclose(unit_intensity(np.array([2.0, 1e6]), 2), [2e-6, 1.0])
    unit = np.array([0.0, 0.3, 1.0], np.float32)
    assert np.array_equal(unit_intensity(unit, 3), unit)  # already in range: unchanged
    assert np.array_equal(unit_intensity(None, 4), np.zeros(4, np.float32))


def test_a_window_of_8_bit_intensities_gives_the_features_of_unit_ones():
    rng = np.random.default_rng(0)
    points = [rng.uniform(-20, 20, (500, 3)).astype(np.float32) for _ in range(2)]
    raw = [rng.integers(0, 256, 500).astype(np.float32) for _ in range(2)]
    eight_bit, _ = window_to_point(points, raw, grid_size=0.5)
    unit, _ = window_to_point(points, [r / 255.0 for r in raw], grid_size=0.5)
    np.testing.assert_allclose(eight_bit.feat.numpy(), unit.feat.numpy(), rtol=1e-6)
