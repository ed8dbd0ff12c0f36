"""`staticmap build` on a small simulated sequence: outputs, ghost report, oracle must-show."""

import dataclasses
import json

import numpy as np
import pytest
import yaml
from typer.testing import CliRunner

from staticmap.cli import app
from staticmap.datasets import open_sequence, write_semantic_kitti
from staticmap.errors import DataError
from staticmap.io.kitti import read_kitti_poses, read_label
from staticmap.io.pcd import write_pcd
from staticmap.io.ply import read_ply
from staticmap.output_policy import MARKER
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig, TrafficConfig

FRAMES = 30


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    config = SimulationConfig(
        frames=FRAMES,
        seed=3,
        standstill=0.0,
        sensor=SensorConfig(beams=32, columns=512),
        traffic=TrafficConfig(moving_cars=20, pedestrians=20, cyclists=8),
    )
    path = tmp_path_factory.mktemp("build") / "sim"
    write_semantic_kitti(path, simulate(config), progress=False)
    return path


def config(**sections):
    return BuildConfig.model_validate({"poses": {"source": "ground-truth"}, **sections})


@pytest.fixture(scope="module")
def oracle_run(sim, tmp_path_factory):
    out = tmp_path_factory.mktemp("oracle")
    report = build_static_map(
        open_sequence(sim), config(labeler={"name": "oracle"}), out, progress=False
    )
    return out, report


def test_oracle_labeler_loses_nothing_static_and_keeps_no_ghost(oracle_run):
    _out, report = oracle_run
    assert report["ghosts_before"] > 500
    assert report["DA"] == 100.0 and report["ghosts_after"] == 0
    assert report["SA"] >= 99.9
    # The given poses are checked as the odometry's are (issue 29): each scan against the last.
    registration = report["registration"]
    assert registration["checked_poses"] == "given"
    assert registration["quality"]["judged_scans"] == FRAMES - 1
    assert registration["quality"]["poor_fit_scans"] == []
    assert registration["quality"]["rmse_median"] < 0.05


def test_outputs_are_complete_and_consistent(oracle_run, sim):
    out, report = oracle_run
    static, raw = read_ply(out / "static_map.ply"), read_ply(out / "raw_map.ply")
    assert set(static) == {"x", "y", "z", "intensity"}
    assert len(static["x"]) == report["static_points"] < len(raw["x"]) == report["raw_points"]
    sequence = open_sequence(sim)
    np.testing.assert_allclose(read_kitti_poses(out / "poses.txt"), sequence.poses, atol=1e-9)
    tum = np.loadtxt(out / "poses_tum.txt")
    assert tum.shape == (FRAMES, 8)
    np.testing.assert_allclose(tum[:, 1:4], sequence.poses[:, :3, 3], atol=1e-6)
    labels = sorted((out / "labels").glob("*.label"))
    assert len(labels) == FRAMES
    predicted = read_label(labels[3], expected=len(sequence[3]))
    assert set(np.unique(predicted)) <= {9, 251}
    saved = BuildConfig.model_validate(yaml.safe_load((out / "config.yaml").read_text()))
    assert saved.labeler.name == "oracle"
    assert json.loads((out / "report.json").read_text())["frames"] == FRAMES
    assert (out / "report.png").stat().st_size > 10_000
    assert report["pose_source"] == "ground-truth"
    assert {"integrate", "free space", "metrics", "write"} <= set(report["seconds"])
    # Nothing hidden but the marker of a complete run (docs/output_folders.md).
    assert [p.name for p in out.iterdir() if p.name.startswith(".")] == [MARKER]


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_free_space_alone_keeps_static_and_clears_every_conflict(sim, tmp_path):
    # On 3 s of a 32-beam drive few ghost voxels are ever seen through with their whole d_p
    # neighbourhood (DUFOMap's rule; the dufomap package removes none of them on the same
    # scans): the removal itself is shown on a constructed scene in test_integrator.py.
    report = build_static_map(
        open_sequence(sim), config(labeler={"name": "none"}), tmp_path, progress=False
    )
    assert report["ghosts_after"] < report["ghosts_before"]
    assert report["SA"] >= 99.9
    assert report["removed_by_free_space_only"] == report["removed_points"] > 0
    assert report["removed_points"] == report["free_space_conflicts_before"]


class Unlabelled:
    """The sequence without labels (and optionally without poses)."""

    def __init__(self, sequence, poses=True):
        self.sequence, self.format, self.path = sequence, sequence.format, sequence.path
        self.poses = sequence.poses if poses else None
        self.has_labels = False

    def __len__(self):
        return len(self.sequence)

    def __getitem__(self, k):
        return dataclasses.replace(
            self.sequence[k],
            labels=None,
            pose=self.sequence[k].pose if self.poses is not None else None,
        )


@pytest.mark.slow
def test_a_sequence_without_labels_gets_a_label_free_report(sim, tmp_path):
    data = Unlabelled(open_sequence(sim))
    report = build_static_map(
        data, config(labeler={"name": "none"}), tmp_path, frames="1:", progress=False
    )
    assert report["ghost_source"].startswith("held-out scans")  # not the removal's own rays
    assert "SA" not in report and report["frames"] == FRAMES - 1
    assert report["held_out_scans"] == 2  # every 10th of 29
    # (on 3 s of 32 beams two held-out scans see through few ghosts: the counting itself is
    # shown on a constructed scene in test_report.py)
    assert report["ghosts_before"] == report["held_out_ghosts_before"] >= 0
    assert report["ghosts_after"] == report["held_out_ghosts_after"] <= report["ghosts_before"]
    with pytest.raises(DataError, match="needs ground-truth labels"):
        build_static_map(data, config(labeler={"name": "oracle"}), tmp_path / "o", progress=False)


@pytest.mark.slow
def test_a_sequence_without_poses_uses_the_odometry(sim, tmp_path):
    data = Unlabelled(open_sequence(sim), poses=False)
    report = build_static_map(
        data, BuildConfig(labeler={"name": "none"}), tmp_path, frames="0:8", progress=False
    )
    assert report["pose_source"] == "smoothed" and report["frames"] == 8
    registration = report["registration"]  # the odometry's statuses and fit, as they came
    assert registration["checked_poses"] == "odometry" and registration["jump_scans"] == []
    assert registration["unconverged_scans"] == []
    assert registration["quality"]["judged_scans"] == 7
    assert registration["smoothed_quality"]["judged_scans"] == 7


def test_unwritable_output_folder_fails_before_any_work(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")

    (tmp_path / "seq").mkdir()

    class Untouchable:
        format, path, poses, has_labels = "x", tmp_path / "seq", None, False

        def __len__(self):
            return 3

        def __getitem__(self, k):
            raise AssertionError("the sequence was read before the output folder was checked")

    with pytest.raises(DataError, match="not writable"):
        build_static_map(Untouchable(), BuildConfig(), blocker / "out")
    result = CliRunner().invoke(
        app, ["build", str(tmp_path / "seq"), "--out", str(blocker / "out")]
    )
    assert result.exit_code != 0 and "not writable" in str(result.exception)


def test_bad_frame_range_and_config_name_the_problem(sim, tmp_path):
    with pytest.raises(DataError, match="--frames"):
        build_static_map(open_sequence(sim), config(), tmp_path, frames="5")
    bad = tmp_path / "bad.yaml"
    bad.write_text("integrator:\n  voxel_size: -1\n")
    result = CliRunner().invoke(
        app, ["build", str(sim), "--out", str(tmp_path / "o"), "--config", str(bad)]
    )
    assert result.exit_code != 0 and "voxel_size" in str(result.exception)


def test_cli_names_a_missing_weights_file_before_any_work(sim, tmp_path):
    result = CliRunner().invoke(
        app,
        ["build", str(sim), "--out", str(tmp_path / "m"), "--weights", str(tmp_path / "nope.pt")],
    )
    assert isinstance(result.exception, DataError) and "nope.pt" in str(result.exception)
    assert not (tmp_path / "m" / "report.json").exists()


def test_cli_build_then_compare(sim, tmp_path):
    settings = tmp_path / "settings.yaml"
    settings.write_text("poses:\n  source: ground-truth\nintegrator:\n  voxel_size: 0.15\n")
    out = tmp_path / "map"
    result = CliRunner().invoke(
        app,
        [
            "build",
            str(sim),
            "--out",
            str(out),
            "--labeler",
            "none",
            "--frames",
            "2:10",
            "--config",
            str(settings),
            "--format",
            "dynamicmap",
        ],
    )
    assert result.exit_code == 0, result.output
    assert "of them left in the static map" in result.output and "SA" in result.output
    assert f"staticmap view {out}" in result.output and "time:" not in result.output
    assert yaml.safe_load((out / "config.yaml").read_text())["integrator"]["voxel_size"] == 0.15
    # the PCD written scan by scan holds the static map's points, with write_pcd's bytes
    static = read_ply(out / "static_map.ply")
    whole = tmp_path / "whole.pcd"
    write_pcd(whole, {axis: static[axis] for axis in "xyz"})
    assert (out / "staticmap_output.pcd").read_bytes() == whole.read_bytes()
    assert len(static["x"]) > 0
    assert sorted(p.name for p in (out / "labels").iterdir())[0] == "000002.label"
    report = json.loads((out / "report.json").read_text())
    result = CliRunner().invoke(
        app, ["compare", str(out / "raw_map.ply"), str(out / "static_map.ply"), "--gt", str(sim)]
    )
    assert result.exit_code == 0, result.output
    rows = {line.split("  ")[0]: line.split() for line in result.output.splitlines()}
    after = rows["ghost points after"]
    assert int(after[-1].replace(",", "")) == report["ghosts_after"]
    assert int(after[-2].replace(",", "")) == report["ghosts_before"]
    assert "labelled points the raw map holds" in result.output  # what the scores count, said
    da = rows["DA %"] if "DA %" in rows else next(r for k, r in rows.items() if k.startswith("DA"))
    assert float(da[-2]) == 0.0  # nothing removed from the raw map: its DA is 0 exactly
