"""End to end: ``staticmap poses`` on a short simulated sequence, and the Python API."""

from __future__ import annotations

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from staticmap.cli import app


@pytest.fixture(scope="module")
def simulated(simulated_sequence):
    return simulated_sequence(25)


def test_poses_command_writes_every_output(simulated, tmp_path):
    from staticmap.io.kitti import read_kitti_poses

    out = tmp_path / "run"
    result = CliRunner().invoke(app, ["poses", str(simulated), "--out", str(out)])
    assert result.exit_code == 0, result.output
    for name in (
        "odometry_poses.txt",
        "poses.txt",
        "poses_tum.txt",
        "trajectory.json",
        "trajectory.png",
        "config.yaml",
    ):
        assert (out / name).is_file(), name
    poses = read_kitti_poses(out / "poses.txt")
    assert poses.shape == (25, 4, 4)
    assert len((out / "poses_tum.txt").read_text().splitlines()) == 25
    summary = json.loads((out / "trajectory.json").read_text())
    assert summary["scans"] == 25 and summary["loop_detection"] is True
    # A short straight-ish drive: no revisit, so smoothing leaves the odometry as it is and
    # the scan-to-map refinement moves each scan by centimetres.
    assert summary["closures"] == []
    odometry = read_kitti_poses(out / "odometry_poses.txt")
    assert np.allclose(poses[:, :3, 3], odometry[:, :3, 3], atol=0.15)
    refinement = summary["refinement"]
    assert refinement["residual_after_cm"] <= refinement["residual_before_cm"]
    error = summary["error"]
    assert error["odometry"]["ate_rmse"] < 0.3
    assert error["smoothed"]["ate_rmse"] <= error["odometry"]["ate_rmse"] + 0.005
    assert "ATE" in result.output


@pytest.mark.slow
def test_no_loops_flag_and_existing_output(simulated, tmp_path):
    out = tmp_path / "run"
    first = CliRunner().invoke(app, ["poses", str(simulated), "--out", str(out), "--no-loops"])
    assert first.exit_code == 0, first.output
    summary = json.loads((out / "trajectory.json").read_text())
    assert summary["loop_detection"] is False and summary["local_maps"] == 0
    again = CliRunner().invoke(app, ["poses", str(simulated), "--out", str(out), "--no-loops"])
    assert again.exit_code != 0  # refuses to overwrite without --overwrite


@pytest.mark.slow  # over 7 s; test_poses_command_writes_every_output runs the chain
def test_python_api_runs_the_same_stages(simulated):
    from staticmap import open_sequence
    from staticmap.poses.pipeline import PosesConfig, estimate_poses

    sequence = open_sequence(simulated)
    result = estimate_poses(sequence, PosesConfig(detect_loops=False), progress=False)
    assert result.poses.shape == (len(sequence), 4, 4)
    assert np.array_equal(result.graph_poses, result.odometry.poses)  # no loops: no graph
    assert result.refinement is not None and not np.array_equal(result.poses, result.graph_poses)
    assert result.errors["odometry"]["frames"] == len(sequence)


@pytest.mark.slow  # over 7 s; test_poses_command_writes_every_output runs the chain
def test_a_drive_without_a_revisit_says_so_at_info_not_as_a_warning(simulated, caplog):
    """A drive that never comes back has no loop to close: normal, one INFO line."""
    import logging

    from staticmap.datasets import open_sequence
    from staticmap.poses.pipeline import estimate_poses

    with caplog.at_level(logging.DEBUG):
        result = estimate_poses(open_sequence(simulated), progress=False)
    assert result.closures == []
    assert [r for r in caplog.records if r.levelno >= logging.WARNING] == []
    said = [
        r.getMessage()
        for r in caplog.records
        if r.levelno == logging.INFO and "loop closure" in r.getMessage()
    ]
    assert len(said) == 1 and "normal for a drive that does not come back" in said[0]
