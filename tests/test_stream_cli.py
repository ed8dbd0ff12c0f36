"""``staticmap stream``: live play, atomic snapshots, Ctrl-C and SIGKILL."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from typer.testing import CliRunner

from staticmap.cli import app
from staticmap.io.ply import read_ply
from staticmap.output_policy import visible_entries
from staticmap.pipeline.files import FILES
from staticmap.pipeline.online_config import OnlineConfig
from staticmap.pipeline.stream import stream_sequence

FRAMES = 12  # the loop-closure CLI tests' drive: simulated once a session
FAST = ["--rate", "0", "--labeler", "oracle", "--poses", "ground-truth"]


@pytest.fixture
def drive(simulated_sequence):
    return simulated_sequence(FRAMES)


def test_stream_writes_snapshots_a_live_line_and_the_build_files(drive, tmp_path):
    out = tmp_path / "live"
    result = CliRunner().invoke(
        app, ["stream", str(drive), "--out", str(out), "--snapshot-every", "5", *FAST]
    )
    assert result.exit_code == 0, result.output
    assert "(snapshot)" in result.stderr and "scans/s" in result.stderr
    assert f"{FRAMES} of {FRAMES} scans" in result.stdout and "p95" in result.stdout
    for name in ("static map", "raw map", "poses", "report", "config", "labels"):
        assert (out / FILES[name]).exists(), name
    report = json.loads((out / FILES["report"]).read_text())
    assert report["stream"]["snapshots"] == 2 and not report["stream"]["interrupted"]
    assert report["online"]["latency"]["scans"] == FRAMES
    assert report["online"]["latency"]["p95_s"] >= report["online"]["latency"]["p50_s"] > 0
    assert not (out / ".staticmap-work-snapshot").exists()
    again = CliRunner().invoke(app, ["stream", str(drive), "--out", str(out), *FAST])
    assert again.exit_code != 0 and "--overwrite" in str(again.exception)


def test_ctrl_c_stops_after_the_scan_in_hand_and_saves_the_map_so_far(drive, tmp_path):
    import staticmap

    out = tmp_path / "live"
    seen = []

    def interrupt_at_four(status):
        seen.append(status)
        if status["scans"] == 4:
            os.kill(os.getpid(), signal.SIGINT)

    before = signal.getsignal(signal.SIGINT)  # SIG_IGN where a shell started us in the background
    report = stream_sequence(
        staticmap.open_sequence(drive),
        out,
        OnlineConfig(labeler={"name": "oracle"}),
        rate=0,
        snapshot_every=100,
        on_status=interrupt_at_four,
        given_poses=True,
    )
    assert report["stream"]["interrupted"] and report["stream"]["scans_played"] == 4
    assert len(seen) == 4 and report["frames"] == 4
    assert len(read_ply(out / FILES["static map"])["x"]) == report["static_points"]
    assert len(list((out / FILES["labels"]).glob("*.label"))) == 4
    assert signal.getsignal(signal.SIGINT) is before  # the handler given back


@pytest.mark.slow
def test_a_stream_killed_between_snapshots_leaves_the_last_complete_one(drive, tmp_path):
    out = tmp_path / "live"
    command = [sys.executable, "-c", "from staticmap.cli import main; main()"]
    process = subprocess.Popen(
        [*command, "stream", str(drive), "--out", str(out), "--snapshot-every", "2", *FAST],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        snapshots = 0
        for line in process.stderr:  # one line per snapshot (not a terminal)
            snapshots += "(snapshot)" in line
            if snapshots == 2:
                break
        time.sleep(0.3)  # between snapshots, or in the middle of the next one
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
    assert snapshots == 2
    points = read_ply(out / FILES["static map"])
    assert len(points["x"]) > 0
    assert [p.name for p in visible_entries(out)] == [FILES["static map"]]
    assert not list(out.glob("*.tmp*"))  # nothing half-written under a visible name


@pytest.mark.parametrize(
    "rate, least, most", [(None, 0.1, 0.5), (20.0, 0.1, 0.5), (0.0, 0.0, 0.05)]
)
def test_the_clock_plays_at_the_recorded_rate_a_given_rate_or_at_once(rate, least, most):
    from staticmap.pipeline.stream import _Clock

    clock = _Clock(rate)
    start = time.perf_counter()
    for stamp in (100.0, 100.05, 100.1):  # recorded at 20 Hz
        clock.wait(stamp)
    assert least <= time.perf_counter() - start < most
