"""A killed or interrupted build leaves the previous complete result or nothing (issue 15).

The build pauses at a stage when $STATICMAP_PAUSE_AT names it (and touches a marker file):
each test kills it there and looks at the output folder.
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from staticmap.datasets import write_semantic_kitti
from staticmap.output_policy import MARKER, read_marker
from staticmap.pipeline.build import PAUSE_ENV
from staticmap.simulation import SimulationConfig, simulate
from staticmap.simulation.config import SensorConfig

ROOT = Path(__file__).resolve().parents[1]
# The default run kills in the three stages that matter most (mid-map, mid-write, complete but
# not yet moved); -m slow adds the others.
STAGES = [
    pytest.param(stage, marks=[] if stage == "integrate" else pytest.mark.slow)
    for stage in ["poses", "read", "integrate", "free space", "metrics", "write", "move"]
]


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    path = tmp_path_factory.mktemp("faults") / "sim"
    config = SimulationConfig(
        frames=6, seed=2, standstill=0.0, sensor=SensorConfig(beams=16, columns=256)
    )
    write_semantic_kitti(path, simulate(config), progress=False)
    return path


def build_command(sim: Path, out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-c",
        "from staticmap.cli import main; main()",
        "build",
        str(sim),
        "--out",
        str(out),
        "--labeler",
        "none",
        "--poses",
        "ground-truth",
        *extra,
    ]


def run_build(sim: Path, out: Path, *extra: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        build_command(sim, out, *extra),
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        timeout=300,
    )


def build_killed_at(sim: Path, out: Path, stage: str, sig: int, *extra: str) -> int:
    """Start a build, wait until it pauses at ``stage``, send ``sig``; its exit status."""
    marker = out.parent / f"paused-{stage.replace(' ', '-')}"
    env = {**os.environ, "PYTHONPATH": str(ROOT), PAUSE_ENV: f"{stage}:{marker}"}
    # As in a terminal: a job started in the background of a non-interactive shell (CI run with
    # `&`) inherits SIGINT ignored, and Python keeps it ignored, so Ctrl-C would never arrive.
    process = subprocess.Popen(
        build_command(sim, out, *extra),
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    try:
        deadline = time.monotonic() + 240
        while not marker.exists():
            assert process.poll() is None, f"the build ended before the {stage!r} stage"
            assert time.monotonic() < deadline, f"never reached the {stage!r} stage"
            time.sleep(0.05)
        os.kill(process.pid, sig)
        return process.wait(60)
    finally:
        process.kill()
        marker.unlink(missing_ok=True)


def run_id(out: Path) -> str:
    return json.loads((out / "report.json").read_text())["run_id"]


@pytest.fixture(scope="module")
def previous(sim, tmp_path_factory):
    """A complete earlier run (6 frames) that every killed --overwrite run must leave intact."""
    out = tmp_path_factory.mktemp("previous") / "map"
    done = run_build(sim, out)
    assert done.returncode == 0, done.stderr
    return out


def listing(folder: Path) -> dict[str, int]:
    return {str(p.relative_to(folder)): p.stat().st_size for p in folder.rglob("*")}


@pytest.mark.parametrize("stage", STAGES)
def test_sigkill_at_any_stage_leaves_the_previous_run_whole(sim, previous, tmp_path, stage):
    out = tmp_path / "map"
    os.system(f"cp -a {previous} {out}")
    before, before_id = listing(out), run_id(out)
    assert (
        build_killed_at(sim, out, stage, signal.SIGKILL, "--overwrite", "--frames", "0:3")
        == -signal.SIGKILL
    )
    assert listing(out) == before and run_id(out) == before_id
    # The next run removes what the killed one left beside the folder, and replaces it whole.
    assert run_build(sim, out, "--overwrite", "--frames", "0:3").returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map"]
    assert sorted(p.name for p in (out / "labels").iterdir()) == [
        "000000.label",
        "000001.label",
        "000002.label",
    ]  # no stale labels of frames 3-5
    assert run_id(out) != before_id and [p.name for p in out.rglob(".*")] == [MARKER]
    assert read_marker(out)["run_id"] == run_id(out)  # the marker names the build it closes


@pytest.mark.parametrize(
    "stage,sig",
    [("integrate", signal.SIGKILL), ("write", signal.SIGTERM), ("free space", signal.SIGINT)],
)
def test_a_killed_first_run_leaves_no_folder(sim, tmp_path, stage, sig):
    out = tmp_path / "new" / "map"
    status = build_killed_at(sim, out, stage, sig)
    assert status != 0
    if sig == signal.SIGKILL:  # nothing can clean up after SIGKILL: only hidden leftovers
        assert not out.exists()
        assert all(p.name.startswith(".map.") for p in out.parent.iterdir())
        assert run_build(sim, out).returncode == 0
        assert sorted(p.name for p in out.parent.iterdir()) == ["map"]
    else:  # SIGTERM and Ctrl-C unwind: the work folder and the parents it made are gone
        assert not (tmp_path / "new").exists()


def test_a_second_build_into_a_busy_folder_is_refused(sim, tmp_path):
    out = tmp_path / "map"
    marker = tmp_path / "paused"
    env = {**os.environ, "PYTHONPATH": str(ROOT), PAUSE_ENV: f"integrate:{marker}"}
    first = subprocess.Popen(
        build_command(sim, out),
        cwd=ROOT,
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 240
        while not marker.exists() and time.monotonic() < deadline and first.poll() is None:
            time.sleep(0.05)
        second = run_build(sim, out, "--overwrite")
        assert second.returncode == 2
        assert f"another run (pid {first.pid}) is writing this output folder" in second.stderr
    finally:
        first.kill()
        first.wait(60)


def test_a_non_empty_folder_needs_overwrite(sim, previous, tmp_path):
    done = run_build(sim, previous, "--frames", "0:2")
    assert done.returncode == 2 and "not empty (pass --overwrite" in done.stderr
    assert len(list((previous / "labels").iterdir())) == 6


@pytest.mark.slow
def test_compare_refuses_maps_of_two_builds(sim, previous, tmp_path):
    other = tmp_path / "other"
    assert run_build(sim, other, "--frames", "0:3").returncode == 0
    mixed = [
        sys.executable,
        "-c",
        "from staticmap.cli import main; main()",
        "compare",
        str(other / "raw_map.ply"),
        str(previous / "static_map.ply"),
    ]
    done = subprocess.run(
        mixed,
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        timeout=120,
    )
    assert done.returncode == 2 and "come from different builds" in done.stderr
    same = mixed[:-2] + [str(other / "raw_map.ply"), str(other / "static_map.ply")]
    done = subprocess.run(
        same,
        cwd=ROOT,
        capture_output=True,
        text=True,
        env={**os.environ, "PYTHONPATH": str(ROOT)},
        timeout=120,
    )
    assert done.returncode == 0, done.stderr
    assert "removed points" in done.stdout
