"""The rough edges of a first real run (issue 13), one test each.

1. labels on some frames only are accepted (poses, build --labeler none, --frames, eval);
2. ``mambamos predict`` without poses estimates them (or takes --poses FILE);
3. a failed build or predict leaves no output folder behind;
4. ``mambamos eval --json`` is strict JSON (null for empty distance bins);
5. ``staticmap info`` on a velodyne/ folder reports that folder.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from mambamos_tiny import TINY_MODEL, write_tiny_sequence
from typer.testing import CliRunner

from mambamos.checkpoint import save_checkpoint
from mambamos.cli import app as mambamos_app
from mambamos.inference.evaluate import MOSEvaluator, format_result
from mambamos.model import MambaMOS
from mambamos.presets import preset
from staticmap.cli import app
from staticmap.datasets import open_sequence, write_semantic_kitti
from staticmap.errors import DataError
from staticmap.io.kitti import write_kitti_poses
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

FRAMES = 6


@pytest.fixture(scope="module")
def partly_labelled(tmp_path_factory):
    """A short simulated drive whose frames 0-2 have no label files (3 of 6 labelled)."""
    config = SimulationConfig(frames=FRAMES, seed=5, sensor=SensorConfig(beams=16, columns=360))
    path = write_semantic_kitti(
        tmp_path_factory.mktemp("partial") / "seq00", simulate(config), progress=False
    )
    for frame in range(3):
        (path / "labels" / f"{frame:06d}.label").unlink()
    return path


@pytest.fixture(scope="module")
def tiny_weights(tmp_path_factory):
    path = tmp_path_factory.mktemp("weights") / "tiny.pt"
    save_checkpoint(MambaMOS(preset("cpu", **TINY_MODEL)), path)
    return path


def test_partial_labels_open_and_info_counts_labelled_frames(partly_labelled):
    sequence = open_sequence(partly_labelled)
    assert sequence.has_labels and sequence.labelled_frames == [3, 4, 5]
    assert sequence[0].labels is None and sequence[4].labels is not None
    result = CliRunner().invoke(app, ["info", str(partly_labelled), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info["labelled_frames"] == 3 and info["scans"] == FRAMES


def test_partial_labels_build_scores_the_labelled_frames(partly_labelled, tmp_path):
    runner = CliRunner()
    none = runner.invoke(
        app,
        [
            "build",
            str(partly_labelled),
            "--out",
            str(tmp_path / "none"),
            "--labeler",
            "none",
            "--poses",
            "ground-truth",
        ],
    )
    assert none.exit_code == 0, none.output
    report = json.loads((tmp_path / "none" / "report.json").read_text())
    assert report["labelled_frames"] == 3 and report["ghost_source"] == "ground-truth labels"
    assert "ghosts scored on the 3 of 6 frames that have labels" in none.output
    compare = runner.invoke(
        app,
        [
            "compare",
            str(tmp_path / "none" / "raw_map.ply"),
            str(tmp_path / "none" / "static_map.ply"),
            "--gt",
            str(partly_labelled),
        ],
    )
    assert compare.exit_code == 0, compare.output
    assert "ground-truth labels" in compare.stdout
    # Frames 0:3 have no labels at all: the build runs and counts ghosts by free space.
    head = runner.invoke(
        app,
        [
            "build",
            str(partly_labelled),
            "--out",
            str(tmp_path / "head"),
            "--labeler",
            "none",
            "--poses",
            "ground-truth",
            "--frames",
            "0:3",
        ],
    )
    assert head.exit_code == 0, head.output
    report = json.loads((tmp_path / "head" / "report.json").read_text())
    assert report["labelled_frames"] == 0 and report["ghost_source"].startswith(
        ("held-out", "none")
    )


def test_partial_labels_poses_command(partly_labelled, tmp_path):
    result = CliRunner().invoke(
        app, ["poses", str(partly_labelled), "--out", str(tmp_path / "p"), "--no-loops"]
    )
    assert result.exit_code == 0, result.output
    assert (tmp_path / "p" / "poses.txt").exists()


def test_partial_labels_eval_scores_labelled_frames(tmp_path, tiny_weights):
    sequence = write_tiny_sequence(tmp_path / "seq", frames=3)
    (sequence / "labels" / "000001.label").unlink()
    result = CliRunner().invoke(
        mambamos_app, ["eval", "--weights", str(tiny_weights), "--data", str(sequence), "--json"]
    )
    assert result.exit_code == 0, result.output
    scores = json.loads(result.stdout)["sequences"][str(sequence)]
    assert scores["frames"] == 2 and scores["unlabelled_frames"] == 1


def test_predict_without_poses_estimates_them_or_takes_a_file(
    partly_labelled, tmp_path, tiny_weights
):
    no_poses = write_semantic_kitti(
        tmp_path / "seq", (s for s in _without_poses(partly_labelled)), progress=False
    )
    assert open_sequence(no_poses).poses is None
    runner = CliRunner()
    result = runner.invoke(
        mambamos_app,
        ["predict", str(no_poses), "--out", str(tmp_path / "est"), "--weights", str(tiny_weights)],
    )
    assert result.exit_code == 0, result.output
    assert len(list((tmp_path / "est" / "predictions").glob("*.label"))) == FRAMES
    poses_file = tmp_path / "poses.txt"
    write_kitti_poses(poses_file, open_sequence(partly_labelled).poses)
    result = runner.invoke(
        mambamos_app,
        [
            "predict",
            str(no_poses),
            "--out",
            str(tmp_path / "file"),
            "--weights",
            str(tiny_weights),
            "--poses",
            str(poses_file),
        ],
    )
    assert result.exit_code == 0, result.output
    assert len(list((tmp_path / "file" / "probabilities").glob("*.npy"))) == FRAMES
    write_kitti_poses(poses_file, open_sequence(partly_labelled).poses[:2])
    result = runner.invoke(
        mambamos_app,
        [
            "predict",
            str(no_poses),
            "--out",
            str(tmp_path / "short"),
            "--weights",
            str(tiny_weights),
            "--poses",
            str(poses_file),
        ],
    )
    assert isinstance(result.exception, DataError)
    assert "poses.txt: frame 2: 2 poses for 6 scans" in str(result.exception)
    assert not (tmp_path / "short").exists()


def _without_poses(path):
    for scan in open_sequence(path):
        scan.pose = None
        yield scan


def test_failed_build_and_predict_leave_nothing_behind(partly_labelled, tmp_path, tiny_weights):
    runner = CliRunner()
    # The oracle needs labels on every frame: frame 0 has none, so the build fails mid-way.
    out = tmp_path / "deep" / "map"
    result = runner.invoke(
        app,
        [
            "build",
            str(partly_labelled),
            "--out",
            str(out),
            "--labeler",
            "oracle",
            "--poses",
            "ground-truth",
        ],
    )
    assert "oracle labeler needs ground-truth labels" in str(result.exception)
    assert not (tmp_path / "deep").exists()  # nor the parent the build made for it
    # An existing (user-made) folder is kept, with nothing added to it.
    kept = tmp_path / "kept"
    kept.mkdir()
    (kept / "notes.txt").write_text("mine")
    result = runner.invoke(
        app,
        [
            "build",
            str(partly_labelled),
            "--out",
            str(kept),
            "--labeler",
            "oracle",
            "--poses",
            "ground-truth",
        ],
    )
    assert result.exit_code != 0
    assert [p.name for p in kept.iterdir()] == ["notes.txt"]
    # predict with a bad poses file fails after the model loads: no folder either.
    bad = tmp_path / "bad_poses.txt"
    bad.write_text("1 2 3\n")
    result = runner.invoke(
        mambamos_app,
        [
            "predict",
            str(partly_labelled),
            "--out",
            str(tmp_path / "pred"),
            "--weights",
            str(tiny_weights),
            "--poses",
            str(bad),
        ],
    )
    assert result.exit_code != 0 and not (tmp_path / "pred").exists()


def test_failed_predict_midway_removes_its_folders(partly_labelled, tmp_path, tiny_weights):
    from mambamos.checkpoint import load_model
    from mambamos.frontend import write_predictions

    class Breaks:
        """A sequence whose fourth scan cannot be read."""

        def __init__(self, inner):
            self.inner, self.path, self.poses = inner, inner.path, inner.poses

        def __len__(self):
            return len(self.inner)

        def __getitem__(self, index):
            if index == 3:
                raise OSError("disk gone")
            return self.inner[index]

    with pytest.raises(OSError):
        write_predictions(
            load_model(tiny_weights),
            Breaks(open_sequence(partly_labelled)),
            tmp_path / "pred",
            progress=False,
        )
    assert not (tmp_path / "pred").exists()


def test_eval_json_is_strict_with_empty_distance_bins():
    evaluator = MOSEvaluator()
    evaluator.add(np.array([3, 1]), np.array([3, 1]), np.array([[5.0, 0, 0], [6.0, 0, 0]]))
    result = evaluator.result()
    assert result["by_distance"][">= 50 m"]["iou"] is None
    text = json.dumps(result, allow_nan=False)  # raises on NaN
    assert "NaN" not in text and json.loads(text)["by_distance"]["20-50 m"]["recall"] is None
    assert ">= 50 m" in format_result(result) and "-" in format_result(result).splitlines()[-1]


def test_info_on_a_velodyne_folder_reports_that_folder(partly_labelled):
    velodyne = partly_labelled / "velodyne"
    result = CliRunner().invoke(app, ["info", str(velodyne), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.stdout)
    assert info["path"] == str(velodyne)
    assert info["read_as"] == str(partly_labelled)
