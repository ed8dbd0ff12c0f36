"""The network's front ends crop as the build does: ``mambamos predict`` and training read the
scans through the sensor-frame crop (``staticmap.crop``), so the ego vehicle's own returns never
reach the network; the cropped points get label 0 and probability NaN."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from mambamos_tiny import TINY_MODEL, tiny_scans
from typer.testing import CliRunner

from mambamos.checkpoint import save_checkpoint
from mambamos.cli import app
from mambamos.frontend import sensor_cropped
from mambamos.model import MambaMOS
from mambamos.presets import preset
from staticmap.crop.view import CropConfig

EGO_POINTS = 60
BOX = CropConfig().box


def in_box(points: np.ndarray) -> np.ndarray:
    low, high = np.asarray(BOX[:3]), np.asarray(BOX[3:])
    return ((points >= low) & (points <= high)).all(axis=1)


def scans_with_ego(frames: int):
    """The tiny drive with returns from the car's own roof (label 0) appended to every scan."""
    rng = np.random.default_rng(7)
    out = []
    for scan in tiny_scans(frames):
        roof = rng.uniform([-0.8, -0.8, -0.6], [0.8, 0.8, -0.3], (EGO_POINTS, 3)).astype(np.float32)
        out.append(
            replace(
                scan,
                points=np.concatenate([scan.points, roof]),
                intensity=np.concatenate([scan.intensity, np.full(EGO_POINTS, 0.5, np.float32)]),
                labels=np.concatenate([scan.labels, np.zeros(EGO_POINTS, np.uint32)]),
            )
        )
    return out


@pytest.fixture
def sequence(tmp_path):
    from staticmap.datasets import write_semantic_kitti

    return write_semantic_kitti(tmp_path / "seq", scans_with_ego(3), progress=False)


@pytest.fixture
def weights(tmp_path):
    path = tmp_path / "tiny.pt"
    save_checkpoint(MambaMOS(preset("cpu", **TINY_MODEL)).eval(), path)
    return path


def _predict(sequence, weights, out, *extra):
    result = CliRunner().invoke(
        app, ["predict", str(sequence), "--out", str(out), "--weights", str(weights), *extra]
    )
    assert result.exit_code == 0, result.output


def test_predict_crops_the_ego_returns_and_labels_them_0(sequence, weights, tmp_path):
    from staticmap.io.kitti import read_label

    _predict(sequence, weights, tmp_path / "out")
    for frame, scan in enumerate(scans_with_ego(3)):
        labels = read_label(tmp_path / "out" / "predictions" / f"{frame:06d}.label")
        moving = np.load(tmp_path / "out" / "probabilities" / f"{frame:06d}.npy")
        assert len(labels) == len(moving) == len(scan.points)
        ego = in_box(scan.points)
        assert ego.sum() == EGO_POINTS and ego[-EGO_POINTS:].all()
        assert (labels[ego] == 0).all() and np.isnan(moving[ego]).all()
        assert set(np.unique(labels[~ego])) <= {9, 251} and np.isfinite(moving[~ego]).all()


def test_no_crop_predicts_every_return(sequence, weights, tmp_path):
    from staticmap.io.kitti import read_label

    _predict(sequence, weights, tmp_path / "out", "--no-crop")
    labels = read_label(tmp_path / "out" / "predictions" / "000000.label")
    assert len(labels) == len(scans_with_ego(1)[0].points)
    assert set(np.unique(labels)) <= {9, 251}


def test_predict_refuses_an_unknown_ego_mode(sequence, weights, tmp_path):
    result = CliRunner().invoke(
        app,
        ["predict", str(sequence), "--out", str(tmp_path / "o"), "-w", str(weights), "--ego", "x"],
    )
    assert result.exit_code != 0 and "--ego" in result.output
    assert not (tmp_path / "o").exists()


def test_sensor_cropped_none_is_the_sequence_and_modes_are_checked(sequence):
    from staticmap.datasets import open_sequence

    data = open_sequence(sequence)
    assert sensor_cropped(data, None) is data
    with pytest.raises(ValueError, match="ego"):
        sensor_cropped(data, "roof")
    view = sensor_cropped(data, "box")
    assert len(view) == len(data) and not in_box(view[0].points).any()
    assert np.array_equal(view.timestamps, data.timestamps) and view.poses is data.poses


def test_training_windows_leave_the_ego_returns_out(sequence):
    from mambamos.training.dataset import MultiScanDataset, keyframe_sequence

    plain = MultiScanDataset([sequence], num_scans=3, grid_size=0.5, augment=False)
    cropped = MultiScanDataset([sequence], num_scans=3, grid_size=0.5, augment=False, ego="box")
    for k in range(3):
        assert in_box(plain.sequences[0][k].points).sum() == EGO_POINTS
        assert not in_box(cropped.sequences[0][k].points).any()
    assert keyframe_sequence(cropped.sequences[0]) == keyframe_sequence(plain.sequences[0])
    # The window in the current scan's frame: the plain one holds the roof, the cropped one not.
    assert in_box(plain[2].point.coord.numpy()).any()
    assert not in_box(cropped[2].point.coord.numpy()).any()
