"""Per-point outputs have one entry per point of the input scan, NaN points included (issue 15)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from mambamos_tiny import TINY_MODEL
from typer.testing import CliRunner

from mambamos.checkpoint import save_checkpoint
from mambamos.cli import app as mambamos_app
from mambamos.model import MambaMOS
from mambamos.presets import preset
from staticmap.cli import app
from staticmap.datasets import open_sequence, write_semantic_kitti
from staticmap.datasets.base import drop_non_finite
from staticmap.io.kitti import read_label
from staticmap.scan import Scan
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

NAN_FRAME, NAN_POINTS = 2, 37


@pytest.fixture(scope="module")
def with_nan(tmp_path_factory):
    """A short simulated drive whose frame 2 has NaN points in its .bin file."""
    config = SimulationConfig(frames=5, seed=3, sensor=SensorConfig(beams=16, columns=256))
    path = write_semantic_kitti(
        tmp_path_factory.mktemp("nan") / "seq", simulate(config), progress=False
    )
    scan_file = path / "velodyne" / f"{NAN_FRAME:06d}.bin"
    values = np.fromfile(scan_file, np.float32).reshape(-1, 4)
    values[5 : 5 + NAN_POINTS, 1] = np.nan
    values.tofile(scan_file)
    return path


def input_points(path, frame: int) -> int:
    return (path / "velodyne" / f"{frame:06d}.bin").stat().st_size // 16


def test_drop_non_finite_marks_the_kept_points_and_composes():
    points = np.arange(30, dtype=np.float32).reshape(10, 3)
    points[[1, 4]] = np.nan
    first = drop_non_finite(Scan(points=points, kept=np.r_[np.ones(10, bool), False]))
    assert first.input_points == 11 and len(first) == 8
    assert first.kept.tolist() == [True, False, True, True, False] + [True] * 5 + [False]
    spread = first.per_input_point(np.arange(8), fill=-1)
    assert spread.tolist() == [0, -1, 1, 2, -1, 3, 4, 5, 6, 7, -1]


def test_build_labels_have_one_entry_per_input_point(with_nan, tmp_path):
    out = tmp_path / "map"
    result = CliRunner().invoke(
        app,
        [
            "build",
            str(with_nan),
            "--out",
            str(out),
            "--labeler",
            "oracle",
            "--poses",
            "ground-truth",
        ],
    )
    assert result.exit_code == 0, result.output
    labels = read_label(out / "labels" / f"{NAN_FRAME:06d}.label")
    assert len(labels) == input_points(with_nan, NAN_FRAME)
    assert (labels[5 : 5 + NAN_POINTS] == 0).all() and (labels[:5] != 0).all()
    assert len(read_label(out / "labels" / "000000.label")) == input_points(with_nan, 0)
    assert json.loads((out / "report.json").read_text())["dropped_points"] == NAN_POINTS


def test_predict_files_have_one_entry_per_input_point(with_nan, tmp_path):
    weights = tmp_path / "tiny.pt"
    save_checkpoint(MambaMOS(preset("cpu", **TINY_MODEL)), weights)
    out = tmp_path / "pred"
    result = CliRunner().invoke(
        mambamos_app, ["predict", str(with_nan), "--out", str(out), "--weights", str(weights)]
    )
    assert result.exit_code == 0, result.output
    labels = read_label(out / "predictions" / f"{NAN_FRAME:06d}.label")
    probability = np.load(out / "probabilities" / f"{NAN_FRAME:06d}.npy")
    assert len(labels) == len(probability) == input_points(with_nan, NAN_FRAME)
    assert (labels[5 : 5 + NAN_POINTS] == 0).all() and np.isnan(
        probability[5 : 5 + NAN_POINTS]
    ).all()
    assert np.isfinite(np.delete(probability, np.s_[5 : 5 + NAN_POINTS])).all()
    # Copied back as the sequence's labels, they are accepted by the readers.
    for frame in range(len(open_sequence(with_nan))):
        (with_nan / "labels" / f"{frame:06d}.label").write_bytes(
            (out / "predictions" / f"{frame:06d}.label").read_bytes()
        )
    assert (
        len(open_sequence(with_nan)[NAN_FRAME].labels)
        == input_points(with_nan, NAN_FRAME) - NAN_POINTS
    )
