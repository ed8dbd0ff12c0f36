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
    # The result, not the stages' workings: a dozen lines at most after the progress bars.
    lines = result.output.replace("\r", "\n").splitlines()
    last_bar = max(k for k, line in enumerate(lines) if "%|" in line)
    after = [line for line in lines[last_bar + 1 :] if line.strip()]
    assert len(after) <= 12, "\n".join(after)
    assert "WARNING" not in result.output and "time:" not in result.output
    assert "ghosts (the input scans' moving points" in result.output
    assert f"staticmap view {tmp_path / 'demo' / 'map'}" in result.output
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


def test_a_second_demo_into_the_same_folder_is_refused_unless_overwrite(tmp_path):
    """The demo follows build's policy: no silent replacement, --overwrite only over a demo."""
    from staticmap.errors import DataError
    from staticmap.output_policy import write_marker

    out = tmp_path / "demo"
    out.mkdir()
    (out / "thesis.tex").write_text("x")
    refused = CliRunner().invoke(app, ["demo", "--out", str(out), "--frames", "10"])
    assert isinstance(refused.exception, DataError) and "not empty" in str(refused.exception)
    refused = CliRunner().invoke(app, ["demo", "--out", str(out), "--overwrite"])
    assert isinstance(refused.exception, DataError) and "thesis.tex" in str(refused.exception)
    built = tmp_path / "built"
    built.mkdir()
    write_marker(built, "build", "0" * 32)
    refused = CliRunner().invoke(app, ["demo", "--out", str(built), "--overwrite"])
    assert isinstance(refused.exception, DataError) and "not a demo" in str(refused.exception)
    assert "simulating" not in refused.output


def test_the_demo_writes_into_staticmap_demo_by_default_which_git_ignores():
    from pathlib import Path

    from staticmap.cli.demo import DEMO_OUT

    ignored = (Path(__file__).resolve().parents[1] / ".gitignore").read_text().splitlines()
    assert DEMO_OUT == Path("staticmap_demo") and "/staticmap_demo/" in ignored
