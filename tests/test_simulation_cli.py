"""`staticmap simulate --randomize`, `--model` and `--sweep`."""

import yaml
from typer.testing import CliRunner

from staticmap.cli import app
from staticmap.simulation import randomized_config


def test_simulate_randomized_writes_the_drawn_config(tmp_path):
    # Seed 16 draws a small town (80 x 58 m) with a raw sweep: quick to build.
    out = tmp_path / "sim"
    args = [
        "simulate",
        str(out),
        "--frames",
        "2",
        "--seed",
        "16",
        "--randomize",
        "--columns",
        "256",
        "--max-range",
        "30",
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    written = yaml.safe_load((out / "simulation.yaml").read_text())
    drawn = randomized_config(16, 2, sensor={"columns": 256, "max_range": 30.0}).model_dump(
        mode="json"
    )
    assert written == drawn and written["sensor"]["columns"] == 256
    assert len(list((out / "velodyne").glob("*.bin"))) == 2


def test_simulate_model_and_sweep_options(tmp_path):
    out = tmp_path / "sim"
    args = [
        "simulate",
        str(out),
        "--frames",
        "1",
        "--model",
        "os1-64",
        "--sweep",
        "raw",
        "--columns",
        "128",
        "--max-range",
        "20",
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    sensor = yaml.safe_load((out / "simulation.yaml").read_text())["sensor"]
    assert sensor["model"] == "os1-64" and sensor["beams"] == 64 and sensor["sweep"] == "raw"
    bad = CliRunner().invoke(app, ["simulate", str(tmp_path / "bad"), "--model", "hdl-128"])
    assert bad.exit_code != 0 and "hdl-128" in str(bad.exception)
