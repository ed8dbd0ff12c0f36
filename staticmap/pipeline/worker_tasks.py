"""The labeler process's side of ``BuildWorker``: label, then share the free-space pass
and draw report.png while the build writes the other outputs.

Messages to the build, on ``events``: ("ready", position) per labelled scan, ("labelled",
seconds) once every scan is, ("cast", {"path", "seconds"}) per free-space task, ("picture",
{"seconds"}) once report.png is written, ("error", details) when anything fails.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import queue
import signal
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from staticmap.labelers.config import LabelerConfig

PARENT_CHECK_S = 1.0  # how often a waiting worker checks that the build is still there
# Unclaimed free-space chunks the worker needs to find to join the pass. Its setup was 1.1-1.5
# CPU s on KITTI-360 (numba and its cached ray kernel, the tracked voxels and block table):
# 5 chunks. With the kernels compiled ahead of time and the table read from the build's file
# (0.012 s) it is well under one chunk (2 scans, about 0.28 s): with R chunks left the build
# ends at about (R chunks + setup) / 2 with the worker, at R alone, so it pays from R = 2.
MIN_SHARED_CHUNKS = 2


def next_message(channel):
    """The next message from the build; exits when the build has gone (killed: it cannot
    stop us then, and this process holds the queue's other end, so no EOF would come)."""
    parent = multiprocessing.parent_process()
    while True:
        try:
            return channel.get(timeout=PARENT_CHECK_S)
        except queue.Empty:
            if parent is not None and not parent.is_alive():
                raise SystemExit(0) from None


def work(
    sequence,
    config: LabelerConfig,
    folder: Path,
    poses,
    events,
    claims,
    draws: bool = False,
    cast_scans=None,
) -> None:
    """The worker: label the scans whose poses arrive, in order, into ``folder``; then cast
    the free-space chunks the build has not claimed yet, and draw (``draws``: the build will
    ask for a picture)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the build's to handle
    try:
        events.put(("labelled", _label(sequence, config, folder, poses, events)))
        # The network's memory went back with _label's locals, before the free-space share
        # needs its own: the process peaks at the larger of the two, not at their sum.
        gc.collect()
        if draws:
            _load_drawing()
        while (task := next_message(poses)) is not None:
            kind, *arguments = task
            done = (
                _cast(folder, claims, *arguments, cast_scans=cast_scans)
                if kind == "cast"
                else _draw(*arguments)
            )
            events.put((kind, done))
    except Exception as error:  # every failure goes back to the build, which raises it
        events.put(
            (
                "error",
                {
                    "type": type(error).__name__,
                    "message": str(error),
                    "traceback": traceback.format_exc(),
                    "path": getattr(error, "path", None),
                    "problem": getattr(error, "problem", str(error)),
                    "frame": getattr(error, "frame", None),
                },
            )
        )
    _leave(events)


def _leave(events) -> None:
    """End the process now that its last message is sent: the interpreter's teardown (torch's
    and the network's, 0.3-1 s) would only keep the build waiting in ``stop``."""
    events.close()
    events.join_thread()  # every message is in the pipe
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)


def _clocks() -> tuple[float, float, float]:
    """Wall (perf counter), this process's CPU and wall-clock seconds now: a stage's start."""
    return time.perf_counter(), time.process_time(), time.time()


def _seconds(stage: str, started: tuple[float, float, float], idle: float = 0.0) -> dict:
    """A stage's seconds since ``started`` (``_clocks``) as the build reads them: wall less
    ``idle``, CPU, and its wall-clock span (both processes share that clock)."""
    start, cpu, clock = started
    return {
        stage: time.perf_counter() - start - idle,
        f"{stage} cpu": time.process_time() - cpu,
        f"{stage} span": (clock, time.time()),
    }


def _label(sequence, config: LabelerConfig, folder: Path, poses, events) -> dict[str, float]:
    """Label the scans whose poses arrive, in order; the labeler's own seconds."""
    from staticmap.labelers import make_labeler

    started = _clocks()
    labeler = make_labeler(config)
    waited = [0.0]  # seconds idle for poses: not the labeler's time

    def posed():
        while True:
            asked = time.perf_counter()
            item = next_message(poses)
            waited[0] += time.perf_counter() - asked
            if item is None:
                return
            position, pose = item
            yield sequence[position], pose

    for position, (_scan, log_odds) in enumerate(labeler.label(posed())):
        # Read only after the "ready" event, so no temporary name is needed.
        np.save(folder / f"mos_{position:06d}.npy", np.asarray(log_odds, np.float32))
        events.put(("ready", position))
    return _seconds("label", started, idle=waited[0])


class _SharedCount:
    """A progress bar's ``update`` that adds to a shared integer (the build's bar reads it)."""

    def __init__(self, value):
        self.value = value

    def update(self, count: int) -> None:
        with self.value.get_lock():
            self.value.value += count


def _cast(
    folder: Path,
    counter,
    setup: str,
    files: list[str],
    held_out: list[bool],
    chunks: int,
    cast_scans=None,
) -> dict:
    """The worker's share of the free-space pass: its tallies, saved in ``folder``;
    ``cast_scans``: a shared integer counting the scans cast, for the build's progress bar."""
    from staticmap.integrator.casting import FreeSpaceCaster, SharedClaims

    started = _clocks()
    claims, tallies = SharedClaims(counter), {}
    # Joins while MIN_SHARED_CHUNKS of the plan's ``chunks`` (the scans of every group of
    # tiles, two a chunk) are unclaimed: chunk number chunks - MIN_SHARED_CHUNKS is not yet.
    if not claims.exhausted(chunks - MIN_SHARED_CHUNKS + 1):
        caster = FreeSpaceCaster.from_setup(Path(setup))
        progress = None if cast_scans is None else _SharedCount(cast_scans)
        cast = caster.cast([Path(f) for f in files], held_out, claims, progress)
        if cast:
            tallies = {**caster.tallies(), "scans": np.array(cast)}
    path = folder / "free_space_tallies.npz"
    np.savez(path, **tallies)
    return {"path": str(path), "seconds": _seconds("free space, labeler process", started)}


def _load_drawing() -> None:
    """Import matplotlib (half a second) and draw a small figure once (fonts, the PNG writer:
    0.1 s off the first real drawing) before the picture is asked for. Done before this
    process's free-space share, not after it: the build casts the chunks this process does
    not claim meanwhile, so the second spends itself on both cores; after the share, the
    build's core idled for it at the end (0.8 s on KITTI-360)."""
    import io

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axis = plt.subplots(figsize=(2, 2), dpi=50)
    axis.imshow(np.ones((4, 4, 3)), origin="lower", interpolation="nearest")
    axis.plot([0, 1], [0, 1], label="path")
    axis.set_title("warm-up")
    axis.set_xlabel("x [m]")
    axis.legend(fontsize=8)
    figure.tight_layout()
    figure.savefig(io.BytesIO(), format="png")
    plt.close(figure)


def _draw(draw, panels: list[dict], path: str) -> dict:
    """``draw(panels, path)`` (the build's picture writer, sent by reference: this layer does
    not import the build's modules); the seconds it took."""
    started = _clocks()
    draw(panels, Path(path))
    return {"seconds": _seconds("picture, labeler process", started)}
