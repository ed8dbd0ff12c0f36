"""`staticmap demo`: simulate, build with the shipped default weights, print the ghost table."""

import json

import pytest
from typer.testing import CliRunner

from staticmap.cli import app


def test_demo_builds_a_clean_map_with_the_default_weights(tmp_path):
    from mambamos.weights import shipped_names

    if "default" not in shipped_names():
        pytest.fail("mambamos/weights/default.pt is missing: the demo needs the shipped weights")
    result = CliRunner().invoke(app, ["demo", "--out", str(tmp_path / "demo"), "--frames", "12"])
    assert result.exit_code == 0, result.output
    assert "ghost points before" in result.output and "DA (dynamic removed) %" in result.output
    report = json.loads((tmp_path / "demo" / "map" / "report.json").read_text())
    assert report["labeler"] == "mambamos" and report["frames"] == 12
    assert report["ghosts_after"] < report["ghosts_before"]
    for name in ("static_map.ply", "raw_map.ply", "report.png", "config.yaml", "poses.txt"):
        assert (tmp_path / "demo" / "map" / name).is_file()


def test_demo_onto_a_file_stops_before_any_work(tmp_path):
    from staticmap.errors import DataError

    target = tmp_path / "not_a_folder"
    target.write_text("x")
    result = CliRunner().invoke(app, ["demo", "--out", str(target), "--frames", "10"])
    assert isinstance(result.exception, DataError), result.output
    assert "not a folder" in str(result.exception)
    assert "simulating" not in result.output  # refused before the simulation
