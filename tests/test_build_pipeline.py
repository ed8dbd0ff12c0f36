"""The labeler in its own process: same labels and map as the one-process build, errors and
Ctrl-C stop the worker."""

import multiprocessing
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from mambamos_tiny import write_tiny_sequence

from staticmap.datasets import open_sequence
from staticmap.errors import DataError
from staticmap.integrator import VoxelMapIntegrator
from staticmap.io.ply import read_ply
from staticmap.pipeline.build import build_static_map
from staticmap.pipeline.config import BuildConfig


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    import torch

    from mambamos.checkpoint import save_checkpoint
    from mambamos.model import MambaMOS
    from mambamos.presets import preset

    folder = tmp_path_factory.mktemp("pipeline")
    torch.manual_seed(0)
    save_checkpoint(MambaMOS(preset("cpu", num_scans=3)).eval(), folder / "w.pt")
    return write_tiny_sequence(folder / "seq", frames=7), folder / "w.pt"


def _config(weights, process: bool, stride: int = 2) -> BuildConfig:
    return BuildConfig.model_validate(
        {
            "labeler": {"weights": str(weights), "window": 3, "stride": stride},
            "poses": {"source": "ground-truth"},
            "output": {"picture": False},
            "pipeline": {"labeler_process": process},
        }
    )


def _outputs(out):
    static = read_ply(out / "static_map.ply")
    labels = {p.name: p.read_bytes() for p in sorted((out / "labels").iterdir())}
    return static, labels


def test_labeler_process_gives_the_labels_and_map_of_the_one_process_build(tiny, tmp_path):
    sequence, weights = tiny
    serial = build_static_map(
        open_sequence(sequence), _config(weights, False), tmp_path / "a", progress=False
    )
    piped = build_static_map(
        open_sequence(sequence), _config(weights, True), tmp_path / "b", progress=False
    )
    assert piped["labeler_process"] and not serial["labeler_process"]
    (static_a, labels_a), (static_b, labels_b) = _outputs(tmp_path / "a"), _outputs(tmp_path / "b")
    assert len(labels_a) == 7 and labels_a == labels_b
    assert static_a.keys() == static_b.keys()
    for name in static_a:
        np.testing.assert_array_equal(static_a[name], static_b[name])
    for key in ("raw_points", "static_points", "removed_points", "removed_by_mos_only"):
        assert serial[key] == piped[key]
    assert piped["seconds"]["label"] > 0 and "label wait" in piped["seconds"]
    # The timeline: both processes' stages, by start, each within the build.
    timeline = piped["timeline"]
    assert {"poses", "integrate", "free space", "write", "label, labeler process"} <= set(timeline)
    assert "label, labeler process" not in serial["timeline"] and "label" in serial["timeline"]
    starts = [first for first, _ in timeline.values()]
    assert starts == sorted(starts) and all(0 <= a <= b for a, b in timeline.values())
    assert timeline["label, labeler process"][1] <= timeline["write"][1]
    assert not (tmp_path / "b" / ".scans").exists()  # the worker's files went with the rest
    assert not multiprocessing.active_children()


def test_an_error_in_the_labeler_process_is_raised_by_the_build(tiny, tmp_path):
    sequence, _ = tiny
    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a checkpoint")
    with pytest.raises(DataError, match="broken.pt"):
        build_static_map(
            open_sequence(sequence), _config(broken, True), tmp_path / "out", progress=False
        )
    assert not (tmp_path / "out").exists()
    assert not multiprocessing.active_children()


def test_ctrl_c_in_a_stage_stops_the_labeler_process(tiny, tmp_path, monkeypatch):
    sequence, weights = tiny

    def interrupted(self, *args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(VoxelMapIntegrator, "integrate_free_space", interrupted)
    with pytest.raises(KeyboardInterrupt):
        build_static_map(
            open_sequence(sequence), _config(weights, True), tmp_path / "out", progress=False
        )
    assert not (tmp_path / "out").exists()
    assert not multiprocessing.active_children()


class _Unpicklable:
    """A sequence whose reader cannot go to another process (like an open ROS bag)."""

    def __init__(self, sequence):
        import threading

        self._sequence, self._lock = sequence, threading.Lock()
        self.format, self.path, self.poses = sequence.format, sequence.path, sequence.poses
        self.has_labels = sequence.has_labels

    def __len__(self):
        return len(self._sequence)

    def __getitem__(self, index):
        return self._sequence[index]


def test_a_reader_that_cannot_go_to_another_process_labels_in_the_build(tiny, tmp_path, caplog):
    sequence, weights = tiny
    report = build_static_map(
        _Unpicklable(open_sequence(sequence)),
        _config(weights, True),
        tmp_path / "out",
        progress=False,
    )
    assert report["labeler_process"] is False and report["frames"] == 7
    assert "the labeler runs in the build's process" in caplog.text


def _gone(pid: int) -> bool:
    try:
        state = open(f"/proc/{pid}/stat").read().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return True
    return state in ("Z", "X")  # a zombie has ended: only its parent's wait is missing


@pytest.mark.slow
@pytest.mark.skipif(not os.path.exists("/proc/self/task"), reason="needs Linux /proc")
def test_a_killed_build_leaves_no_labeler_process_behind(tiny, tmp_path):
    from staticmap.pipeline.build import PAUSE_ENV

    sequence, weights = tiny
    (tmp_path / "config.yaml").write_text("labeler:\n  window: 3\n")
    marker = tmp_path / "paused"
    root = Path(__file__).resolve().parents[1]
    build = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "from staticmap.cli import main; main()",
            "build",
            str(sequence),
            "--out",
            str(tmp_path / "out"),
            "--weights",
            str(weights),
            "--poses",
            "ground-truth",
            "--config",
            str(tmp_path / "config.yaml"),
        ],
        cwd=root,
        env={**os.environ, "PYTHONPATH": str(root), PAUSE_ENV: f"free space:{marker}"},
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 120
        while not marker.exists():
            assert build.poll() is None and time.monotonic() < deadline
            time.sleep(0.05)
        children = [
            int(pid)
            for pid in Path(f"/proc/{build.pid}/task/{build.pid}/children").read_text().split()
        ]
        assert children  # the labeler process (and multiprocessing's resource tracker)
        os.kill(build.pid, signal.SIGKILL)
        build.wait(30)
        deadline = time.monotonic() + 30
        while not all(_gone(pid) for pid in children):
            assert time.monotonic() < deadline, "the labeler process outlived the killed build"
            time.sleep(0.2)
    finally:
        build.kill()


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_the_labeler_process_draws_the_picture_of_the_one_process_build(tiny, tmp_path):
    sequence, weights = tiny
    reports = {}
    for name, process in (("a", False), ("b", True)):
        config = _config(weights, process).model_copy(deep=True)
        config.output.picture = True
        reports[name] = build_static_map(
            open_sequence(sequence), config, tmp_path / name, progress=False
        )
    assert "picture, labeler process" in reports["b"]["seconds"]
    assert "picture, labeler process" not in reports["a"]["seconds"]
    assert (tmp_path / "a" / "report.png").read_bytes() == (
        tmp_path / "b" / "report.png"
    ).read_bytes()
    # No temporary file left: the only hidden file is the marker of a complete run.
    assert [p.name for p in (tmp_path / "b").rglob(".*")] == [".staticmap-run.json"]
    assert not multiprocessing.active_children()


@pytest.mark.slow  # over 5 s: the default run stays under 10 minutes on 2 cores
def test_an_error_drawing_in_the_labeler_process_is_raised(tiny, tmp_path):
    from staticmap.pipeline.inputs import FrameRange
    from staticmap.pipeline.picture import plot_raster_panels
    from staticmap.pipeline.worker import BuildWorker

    sequence, weights = tiny
    view = FrameRange(open_sequence(sequence), range(7))
    config = _config(weights, True).labeler
    with BuildWorker(view, config, tmp_path / "labels") as process:
        for position in range(len(view)):
            process.put(position, view.poses[position])
        process.close()
        assert len(list(process.results(len(view)))) == 7
        process.draw(plot_raster_panels, [{"no points": None}], tmp_path / "report.png")
        with pytest.raises(RuntimeError, match="labeler process: KeyError"):
            process.finish()
    assert not (tmp_path / "report.png").exists()
    assert not multiprocessing.active_children()


def test_kiss_icp_leaves_the_worker_its_core():
    from staticmap.pipeline.config import BuildConfig
    from staticmap.pipeline.effective import before_poses

    cores = len(os.sched_getaffinity(0))
    beside = before_poses(BuildConfig(), with_worker=True).poses
    assert beside.chain.odometry.max_num_threads == max(1, cores - 1)
    assert BuildConfig().poses.chain.odometry.max_num_threads == 0  # the default is left as it was
    alone = before_poses(BuildConfig(), with_worker=False).poses
    assert alone.chain.odometry.max_num_threads == 0  # one process: every core
    chosen = BuildConfig.model_validate({"poses": {"chain": {"odometry": {"max_num_threads": 3}}}})
    assert before_poses(chosen, with_worker=True).poses.chain.odometry.max_num_threads == 3


@pytest.mark.slow
def test_ctrl_c_while_the_labeler_process_draws_stops_it(tiny, tmp_path, monkeypatch):
    from staticmap.pipeline import outputs

    sequence, weights = tiny

    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(outputs, "write_maps", interrupted)  # after the picture was asked for
    config = _config(weights, True).model_copy(deep=True)
    config.output.picture = True
    with pytest.raises(KeyboardInterrupt):
        build_static_map(open_sequence(sequence), config, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()
    assert not multiprocessing.active_children()


def test_kiss_icp_on_one_thread_gives_the_poses_of_every_thread(tiny):
    from staticmap.pipeline.inputs import FrameRange
    from staticmap.poses.pipeline import PosesConfig, resolve_config, run_odometry

    sequence, _ = tiny
    view = FrameRange(open_sequence(sequence), range(7))
    poses = []
    for threads in (0, 1):
        config = resolve_config(PosesConfig(detect_loops=False), view)
        config.odometry.max_num_threads = threads
        poses.append(run_odometry(view, config.odometry, progress=False).poses)
    # Only the order of kiss-icp's sums differs (as between two runs on every thread).
    np.testing.assert_allclose(poses[0], poses[1], rtol=0, atol=1e-9)


def test_the_labeler_process_ends_by_itself_once_its_last_message_is_sent(tiny, tmp_path):
    """The worker leaves without the interpreter's teardown (os._exit) only after its
    messages are flushed: every label and its seconds arrive, and it exits with 0."""
    from staticmap.pipeline.inputs import FrameRange
    from staticmap.pipeline.worker import BuildWorker

    sequence, weights = tiny
    view = FrameRange(open_sequence(sequence), range(7))
    with BuildWorker(view, _config(weights, True).labeler, tmp_path / "labels") as process:
        for position in range(len(view)):
            process.put(position, view.poses[position])
        process.close()
        assert [position for position, _ in process.results(len(view))] == list(range(7))
        seconds = process.finish()
        assert seconds["label"] > 0 and "label cpu" in seconds
        process._process.join(timeout=30)  # not stopped: it ends by itself
        assert process._process.exitcode == 0
    assert not multiprocessing.active_children()
