"""`staticmap simulate` then `staticmap info` from the command line (issue 2)."""

import json

import pytest
from typer.testing import CliRunner

from staticmap.cli import app


@pytest.fixture(scope="module")
def simulated(tmp_path_factory):
    out = tmp_path_factory.mktemp("cli") / "sim"
    result = CliRunner().invoke(app, ["simulate", str(out), "--frames", "30", "--seed", "7"])
    assert result.exit_code == 0, result.output
    return out


def test_simulate_writes_the_semantic_kitti_layout(simulated):
    assert len(list((simulated / "velodyne").glob("*.bin"))) == 30
    assert len(list((simulated / "labels").glob("*.label"))) == 30
    for name in ("poses.txt", "calib.txt", "times.txt", "simulation.yaml"):
        assert (simulated / name).is_file()
    assert not list(simulated.parent.glob(".*partial"))


def test_info_reports_scans_labels_poses_and_moving_fraction(simulated):
    result = CliRunner().invoke(app, ["info", str(simulated), "--json"])
    assert result.exit_code == 0, result.output
    info = json.loads(result.output[result.output.index("{") :])
    assert info["scans"] == 30
    assert info["has_labels"] and info["has_poses"]
    assert 0.005 < info["moving_fraction"] < 0.15


def test_simulate_refuses_to_overwrite(simulated):
    result = CliRunner().invoke(app, ["simulate", str(simulated), "--frames", "2"])
    assert result.exit_code != 0
    assert len(list((simulated / "velodyne").glob("*.bin"))) == 30
