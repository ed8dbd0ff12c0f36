"""The training-window transforms that remove appearance shortcuts (mambamos.training.window_augment)."""

from __future__ import annotations

import numpy as np
import pytest
from mambamos_tiny import tiny_scans, write_tiny_sequence

from mambamos.labels import MOS_MOVABLE, MOS_MOVING
from mambamos.training.dataset import MultiScanDataset, scan_window
from mambamos.training.window_augment import (
    WindowAugmentConfig,
    at_rest,
    augment_window,
    freeze_objects,
    frozen_window,
    window_offsets,
)
from mambamos.training.window_motion import (
    height_change,
    inject_motion,
    intensity_change,
    occlude_regions,
    porous_regions,
    pose_noise,
    sweep_distortion,
)
from staticmap.scan import Scan


def town_scans(frames: int = 4) -> list[Scan]:
    """A wall and a bush beside a road, a car passing at 10 m/s (instance 7); sensor at 5 m/s."""
    rng = np.random.default_rng(3)
    scans = []
    for k in range(frames):
        pose = np.eye(4)
        pose[0, 3] = 0.5 * k
        ground = np.column_stack(
            [rng.uniform(-20, 20, 3000), rng.uniform(-8, 8, 3000), np.full(3000, -1.7)]
        )
        wall = np.column_stack(
            [rng.uniform(-20, 20, 3000), np.full(3000, 9.0), rng.uniform(-1.7, 3.0, 3000)]
        )
        bush = rng.normal(0, 0.6, (800, 3)) + [4.0, -7.0, -1.0]
        car = rng.uniform(-1, 1, (600, 3)) * [2.0, 0.9, 0.7] + [-10.0 + 1.0 * k, 3.0, -0.9]
        world = np.concatenate([ground, wall, bush, car])
        labels = np.concatenate(
            [np.full(3000, 40), np.full(3000, 50), np.full(800, 70), np.full(600, 252 | (7 << 16))]
        ).astype(np.uint32)
        scans.append(
            Scan(
                points=(world - pose[:3, 3]).astype(np.float32),
                index=k,
                timestamp=0.1 * k,
                intensity=rng.uniform(0, 1, len(world)).astype(np.float32),
                labels=labels,
                pose=pose,
            )
        )
    return scans[::-1][:frames]  # current (newest) first


@pytest.fixture
def window():
    return scan_window(town_scans())


def test_scan_window_origins_and_times(window):
    assert np.allclose(window.origins[:, 0], [0.0, -0.5, -1.0, -1.5])
    assert np.allclose(window.seconds, [0.0, 0.1, 0.2, 0.3])
    assert set(np.unique(window.classes[0])) == {1, 3}
    assert set(np.unique(window.instance[0])) == {0, 7}


def test_frozen_window_repeats_the_current_scan_at_rest(window):
    rng = np.random.default_rng(0)
    frozen = frozen_window(window, rng, noisy=False)
    assert len(frozen) == len(window)
    for i in range(len(frozen)):
        assert np.array_equal(frozen.points[i], window.points[0])
        assert not (frozen.classes[i] == MOS_MOVING).any()
        assert (frozen.classes[i] == MOS_MOVABLE).sum() == (window.classes[0] == MOS_MOVING).sum()
    assert np.allclose(frozen.origins, window.origins[0])
    noisy = frozen_window(window, rng, noisy=True)
    assert len(noisy.points[1]) < len(window.points[0])  # fresh dropout
    assert np.array_equal(noisy.points[0], window.points[0])


def test_frozen_object_stands_where_the_current_scan_sees_it(window):
    frozen = freeze_objects(window, np.random.default_rng(0), probability=1.0)
    car_now = window.points[0][window.classes[0] == MOS_MOVING]
    for i in range(len(frozen)):
        assert not (frozen.classes[i] == MOS_MOVING).any()
        car = frozen.points[i][frozen.instance[i] == 7]
        # Every copy lies within jitter of the current car's place (the old trail is gone).
        assert np.abs(car.mean(0) - car_now.mean(0)).max() < 0.1
    assert freeze_objects(window, np.random.default_rng(0), probability=0.0) is window


def test_injected_chunks_move_and_are_labelled_moving(window):
    static_window = freeze_objects(window, np.random.default_rng(0), 1.0)  # no real mover left
    moved = inject_motion(static_window, np.random.default_rng(5), (5.0, 5.0))
    now = moved.classes[0] == MOS_MOVING
    assert now.sum() >= 10
    # In the current scan the chunk stands where it was (same points); older copies moved away.
    assert np.array_equal(moved.points[0], static_window.points[0])
    oldest = moved.points[-1][moved.classes[-1] == MOS_MOVING]
    assert len(oldest) and np.linalg.norm(oldest.mean(0) - moved.points[0][now].mean(0)) > 0.5
    assert not np.isin(moved.semantic[0][now], (40, 44, 48, 49, 60, 72)).any()  # ground never moves


def test_porous_regions_redraw_static_points_in_every_scan(window):
    frozen = frozen_window(window, np.random.default_rng(0), noisy=False)
    porous = porous_regions(frozen, np.random.default_rng(2))
    changed = [
        not np.array_equal(p, frozen.points[0][: len(p)]) or len(p) != len(frozen.points[0])
        for p in porous.points
    ]
    assert all(changed)
    assert not np.array_equal(porous.points[1], porous.points[2])  # a fresh draw per scan
    assert all(not (c == MOS_MOVING).any() for c in porous.classes)


def test_occluded_regions_hide_static_points_from_some_scans(window):
    hidden = occlude_regions(window, np.random.default_rng(6))
    lost = [len(a) - len(b) for a, b in zip(window.points, hidden.points)]
    assert any(n > 0 for n in lost) and all(n >= 0 for n in lost)
    assert all(
        (b == MOS_MOVING).sum() == (a == MOS_MOVING).sum()
        for a, b in zip(window.classes, hidden.classes)
    )


def test_pose_noise_keeps_the_current_scan_and_moves_older_ones_rigidly(window):
    noisy = pose_noise(window, np.random.default_rng(1), (0.05, 0.3))
    assert np.array_equal(noisy.points[0], window.points[0])
    a, b = window.points[1], noisy.points[1]
    assert 0.0 < np.abs(a - b).max() < 0.5
    distances = lambda x: np.linalg.norm(x[:50] - x[50:100], axis=1)  # noqa: E731
    assert np.allclose(distances(a), distances(b), atol=1e-3)  # rigid


def test_sweep_distortion_shifts_points_by_the_in_sweep_motion(window):
    distorted = sweep_distortion(window, np.random.default_rng(4))
    shift = np.abs(distorted.points[0] - window.points[0])
    assert 0.0 < shift.max() <= 0.5 + 1e-4  # 5 m/s over one 0.1 s sweep
    assert np.allclose(shift[:, 1:], 0.0, atol=1e-5)  # the sensor moves along x only


def test_intensity_height_and_offsets():
    scans = tiny_scans(4)[::-1]
    window = scan_window(scans)
    rng = np.random.default_rng(0)
    changed = intensity_change(window, rng)
    assert all(np.all((i >= 0) & (i <= 1)) for i in changed.intensity)
    raised = height_change(window, rng)
    dz = raised.points[0][:, 2] - window.points[0][:, 2]
    assert np.allclose(dz, dz[0]) and np.allclose(
        raised.origins[:, 2] - window.origins[:, 2], dz[0]
    )
    config = WindowAugmentConfig(stride=1.0, strides=(5,), short=0.0, single=0.0)
    assert window_offsets(rng, 4, config) == [0, 5, 10, 15]
    short = WindowAugmentConfig(stride=0.0, short=1.0, single=0.0)
    assert {len(window_offsets(rng, 8, short)) for _ in range(200)} == set(range(2, 8))
    assert window_offsets(rng, 8, WindowAugmentConfig(single=1.0)) == [0]
    assert np.array_equal(at_rest(np.array([0, 1, 2, 3])), [0, 1, 2, 2])


def test_augment_window_and_the_training_dataset(tmp_path):
    window = scan_window(town_scans())
    for seed in range(12):
        out = augment_window(window, np.random.default_rng(seed), WindowAugmentConfig())
        assert len(out) == len(window)
        for p, i, c in zip(out.points, out.intensity, out.classes):
            assert p.dtype == np.float32 and len(p) == len(i) == len(c)
    folder = write_tiny_sequence(tmp_path / "seq", frames=6)
    dataset = MultiScanDataset(
        [folder], num_scans=3, grid_size=0.5, window_augment=WindowAugmentConfig(single=0.5)
    )
    for index in range(len(dataset)):
        sample = dataset[index]
        if int(sample.point.tn.max()) == 0:  # a single scan: nothing is labelled moving
            assert not (sample.target == MOS_MOVING).any()
    plain = MultiScanDataset(
        [folder], num_scans=3, grid_size=0.5, augment=False, window_augment=WindowAugmentConfig()
    )
    assert plain.window_augment is None  # evaluation samples are never transformed
