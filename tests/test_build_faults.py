"""An interrupted build (Ctrl-C or kill) never leaves a truncated PLY, JSON or label file."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from staticmap.datasets import write_semantic_kitti
from staticmap.io.ply import read_ply
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "sim"
    config = SimulationConfig(frames=12, seed=2, standstill=0.0,
                              sensor=SensorConfig(beams=32, columns=512))
    write_semantic_kitti(path, simulate(config), progress=False)
    return path


def start_build(sim: Path, out: Path) -> subprocess.Popen:
    command = [sys.executable, "-c", "from staticmap.cli import main; main()", "build", str(sim),
               "--out", str(out), "--labeler", "none", "--poses", "ground-truth"]
    return subprocess.Popen(command, cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env={**os.environ, "PYTHONPATH": str(ROOT)})


def wait_for(condition, process, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if condition():
            return True
        if process.poll() is not None:
            return False
        time.sleep(0.02)
    return False


def assert_no_truncated_output(out: Path) -> None:
    for path in out.iterdir():
        if path.name.startswith("."):
            continue  # temporary names (only a SIGKILL can leave them behind)
        if path.suffix == ".ply":
            read_ply(path)  # raises on a truncated file
        elif path.suffix == ".json":
            json.loads(path.read_text())
    for label in (out / "labels").glob("*.label") if (out / "labels").exists() else []:
        assert label.stat().st_size % 4 == 0


def test_killed_while_writing_leaves_only_complete_files(sim, tmp_path):
    out = tmp_path / "out"
    process = start_build(sim, out)
    try:
        assert wait_for(lambda: (out / "raw_map.ply").exists(), process), "never reached writing"
        process.send_signal(signal.SIGKILL)
        process.wait(30)
    finally:
        process.kill()
    assert (out / "raw_map.ply").exists()
    assert_no_truncated_output(out)
    assert not (out / "report.json").exists()  # written last, so the run reads as unfinished


def test_ctrl_c_mid_build_cleans_up_its_temporary_files(sim, tmp_path):
    out = tmp_path / "out"
    process = start_build(sim, out)
    try:
        work = lambda: [p for p in out.glob(".staticmap-work-*/scan_*.npz")]  # noqa: E731
        assert wait_for(lambda: len(work()) >= 3, process), "never started integrating"
        process.send_signal(signal.SIGINT)
        assert process.wait(60) != 0
    finally:
        process.kill()
    # The build created OUT, so a failed build removes it whole (issue 13, rough edge 3).
    assert not out.exists(), "a build interrupted by Ctrl-C left its output folder behind"
