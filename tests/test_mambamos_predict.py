"""The prediction API (every scan of a window), the .label/.npy writer, the predict command,
and the shipped default weights."""

from __future__ import annotations

import numpy as np
import pytest
from mambamos_tiny import TINY_MODEL, tiny_scans, write_tiny_sequence
from typer.testing import CliRunner

from mambamos.checkpoint import load_model, save_checkpoint
from mambamos.cli import app
from mambamos.inference.predict import (
    moving_probability,
    predict_window,
    predict_window_moving,
    to_semantic_kitti,
)
from mambamos.model import MambaMOS
from mambamos.presets import preset
from mambamos.weights import WEIGHTS_DIR, resolve_weights
from staticmap.errors import DataError


@pytest.fixture(scope="module")
def model():
    return MambaMOS(preset("cpu", **TINY_MODEL)).eval()


def test_window_prediction_covers_every_point_of_every_scan(model):
    scans = tiny_scans(3)[::-1]  # current first
    probs = predict_window(model, scans)
    assert [len(p) for p in probs] == [len(s.points) for s in scans]
    for p in probs:
        assert p.shape[1] == 4 and np.allclose(p.sum(axis=1), 1.0, atol=1e-5)
    again = predict_window(model, scans, poses=[s.pose for s in scans])
    assert all(np.array_equal(a, b) for a, b in zip(probs, again))  # repeatable in eval mode
    assert moving_probability(probs[0]).shape == (len(scans[0].points),)


def test_moving_column_alone_is_the_full_predictions_column(model):
    scans = tiny_scans(3)[::-1]
    moving = predict_window_moving(model, scans)
    for full, column in zip(predict_window(model, scans), moving):
        assert column.dtype == np.float32
        assert np.array_equal(column, moving_probability(full).astype(np.float32))


def test_semantic_kitti_ids():
    probs = np.array([[0.1, 0.2, 0.1, 0.6], [0.1, 0.6, 0.1, 0.2], [0.1, 0.2, 0.6, 0.1]])
    assert to_semantic_kitti(probs).tolist() == [251, 9, 9]


def test_predict_command_writes_labels_and_probabilities(model, tmp_path):
    from staticmap.io.kitti import read_label

    sequence = write_tiny_sequence(tmp_path / "seq", frames=3)
    save_checkpoint(model, tmp_path / "tiny.pt")
    result = CliRunner().invoke(
        app,
        [
            "predict",
            str(sequence),
            "--out",
            str(tmp_path / "out"),
            "--weights",
            str(tmp_path / "tiny.pt"),
        ],
    )
    assert result.exit_code == 0, result.output
    for frame, scan in enumerate(tiny_scans(3)):
        labels = read_label(tmp_path / "out" / "predictions" / f"{frame:06d}.label")
        moving = np.load(tmp_path / "out" / "probabilities" / f"{frame:06d}.npy")
        assert len(labels) == len(moving) == len(scan.points)
        assert set(np.unique(labels)) <= {9, 251} and moving.dtype == np.float32


def test_predict_gates_by_default_and_no_gate_writes_the_networks_own(model, tmp_path):
    """The gate only takes flags away: every point moving after it was moving without it."""
    from staticmap.io.kitti import read_label

    sequence = write_tiny_sequence(tmp_path / "seq", frames=3)
    save_checkpoint(model, tmp_path / "tiny.pt")
    written = {}
    for name, extra in (("gated", []), ("network", ["--no-gate"])):
        command = ["predict", str(sequence), "--out", str(tmp_path / name)]
        result = CliRunner().invoke(app, command + ["--weights", str(tmp_path / "tiny.pt")] + extra)
        assert result.exit_code == 0, result.output
        written[name] = [
            read_label(tmp_path / name / "predictions" / f"{frame:06d}.label") for frame in range(3)
        ]
    for gated, network in zip(written["gated"], written["network"]):
        assert len(gated) == len(network)
        assert not np.any((gated == 251) & (network != 251))


def test_unknown_weight_name_is_a_data_error():
    with pytest.raises(DataError, match="shipped"):
        resolve_weights("no_such_weights")


def test_default_weights_ship_inside_the_package():
    path = WEIGHTS_DIR / "default.pt"
    assert path.exists() and path.stat().st_size <= 20 * 1024 * 1024
    model = load_model("default")
    assert model.config.grid_size == 0.25 and model.config.num_scans == 8
    assert not model.training
