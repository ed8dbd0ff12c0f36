"""The build's worker: a process of its own that labels while the build does everything else,
then casts a share of the free space and draws report.png (``worker_tasks``: its side).

On two cores the MOS network (one torch thread) runs beside odometry, integration and the
free-space pass instead of after them. The build sends the MOS pose of each scan as soon as
odometry has it (a few bytes: the worker reads the scans itself); the worker writes each
scan's fused log-odds into ``folder`` and reports its position, in order. Nothing but poses
and positions crosses the queues, so memory does not grow however far the worker lags.

Errors in the worker come back as the same error (a ``DataError`` still names the file and
the frame); leaving the ``with`` block for any reason, Ctrl-C included, stops the worker.
"""

from __future__ import annotations

import logging
import multiprocessing
import pickle
import queue
import time
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

from staticmap.blas import one_blas_thread_env
from staticmap.errors import DataError
from staticmap.labelers.config import LabelerConfig
from staticmap.pipeline.spawn_main import main_script_hidden
from staticmap.pipeline.worker_tasks import work

logger = logging.getLogger(__name__)

POLL_S = 0.5  # how often a wait checks that the worker is still alive


class NotPicklable(RuntimeError):
    """The sequence cannot go to another process (a reader holding an open bag, say)."""


def start_worker(
    sequence, config: LabelerConfig, folder: str | Path, draws: bool = False
) -> "BuildWorker | None":
    """A ``BuildWorker``, or None (with a warning) where the sequence cannot be sent to one:
    the build then labels in its own process, as with ``pipeline.labeler_process`` false."""
    try:
        return BuildWorker(sequence, config, folder, draws)
    except NotPicklable as error:
        logger.warning(
            "%s: the labeler runs in the build's process (the reader cannot be sent "
            "to another one: %s)",
            getattr(sequence, "path", "sequence"),
            error,
        )
        return None


class LabelsLater:
    """The labeler the build's own process sees while a ``BuildWorker`` labels: no
    log-odds yet (the integrator takes them later)."""

    needs_labels = False

    def __init__(self, config: LabelerConfig):
        self.name = config.name

    def label(self, scans):
        for scan, _pose in scans:
            yield scan, None


class BuildWorker:
    """``put(position, pose)`` for every scan, ``close()``, then ``results()`` in order."""

    def __init__(self, sequence, config: LabelerConfig, folder: str | Path, draws: bool = False):
        """``draws``: a picture will be asked for (``draw``), so the worker readies matplotlib
        while it would otherwise wait for it."""
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        context = multiprocessing.get_context("spawn")  # no forked torch or open readers
        self._poses = context.Queue()  # poses, None, tasks (free space, picture), None
        self._events = context.Queue()
        self._claims = context.Value("i", 0)  # the free-space chunks claimed so far
        self._cast_scans = context.Value("i", 0)  # the scans of the worker's share cast so far
        self._ready: set[int] = set()
        self.seconds: dict[str, float] = {}  # the worker's own, once it has labelled
        self._labelled = False
        self._finished = False  # every task done: the worker ends by itself
        self._cast: str | None = None  # the file of the worker's free-space tallies
        self._drawing = 0  # pictures asked for and not yet written
        self.waited = 0.0  # seconds the build waited for the worker's free-space tallies
        arguments = (
            sequence,
            config,
            self.folder,
            self._poses,
            self._events,
            self._claims,
            draws,
            self._cast_scans,
        )
        self._process = context.Process(
            target=work, name="staticmap-labeler", daemon=True, args=arguments
        )
        try:  # spawn pickles the sequence here, before any process exists
            with one_blas_thread_env(), main_script_hidden((sequence, config)):
                self._process.start()
        except (TypeError, AttributeError, pickle.PicklingError) as error:
            self._close_queues()
            raise NotPicklable(f"{error}") from error

    def __enter__(self) -> "BuildWorker":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def put(self, position: int, pose: np.ndarray) -> None:
        """The MOS pose of the scan at ``position`` of the sequence (in order)."""
        self._poses.put((position, np.asarray(pose, np.float64)))

    def close(self) -> None:
        """No more poses: the worker finishes the last windows."""
        self._poses.put(None)

    def check(self) -> None:
        """Raise the worker's error now, if it had one (does not wait)."""
        self._drain(block=False)

    def results(self, count: int) -> Iterator[tuple[int, np.ndarray]]:
        """``(position, log-odds)`` of positions 0..count-1, each once its labels are ready."""
        for position in range(count):
            while position not in self._ready:
                self._drain(block=True)
            path = self._file(position)
            log_odds = np.load(path)
            path.unlink()
            yield position, log_odds

    def cast(self, setup: Path, files: list[Path], held_out: list[bool], chunks: int):
        """Ask the worker to cast free-space chunks (``chunks`` of them in the plan) once it
        has labelled every scan; the claims the build's process shares with it
        (``FreeSpaceCaster.cast``)."""
        from staticmap.integrator.casting import SharedClaims

        self._poses.put(("cast", str(setup), [str(f) for f in files], list(held_out), int(chunks)))
        return SharedClaims(self._claims)

    def scans_cast(self) -> int:
        """Scans of the free-space pass the worker has cast so far."""
        return int(self._cast_scans.value)

    def cast_result(
        self, on_wait: Callable[[], None] | None = None
    ) -> dict[str, np.ndarray] | None:
        """The worker's free-space tallies (None: it cast no scan); ``on_wait`` is called
        every POLL_S while the worker still casts (a progress bar reads ``scans_cast``)."""
        start = time.perf_counter()
        while self._cast is None:
            self._drain(block=True, timeout_returns=True)
            if on_wait is not None:
                on_wait()
        self.waited += time.perf_counter() - start  # mostly: the worker still labelling
        with np.load(self._cast) as data:
            tallies = {name: data[name] for name in data.files}
        return tallies or None

    def draw(
        self, draw: Callable[[list[dict], Path], Path], panels: list[dict], path: Path
    ) -> None:
        """Ask the worker to write the picture ``path`` with ``draw(panels, path)`` (a
        module-level function: it goes by name); ``finish`` waits for it. The worker takes
        tasks in order: after its free-space share."""
        self._poses.put(("picture", draw, panels, str(path)))
        self._drawing += 1

    def finish(self) -> dict[str, float]:
        """Let the worker end (after ``results``) once its pictures are written; its own
        seconds per stage. It then leaves without the interpreter's teardown (torch's: 0.3-1
        s), so ``stop``, after the build's report, finds it ended or ending."""
        self._poses.put(None)  # no more tasks
        while not self._labelled or self._drawing:
            self._drain(block=True)
        self._finished = True
        return self.seconds

    def stop(self) -> None:
        """Stop the worker (at once if it is still labelling or drawing, else once it has
        ended by itself) and free the queues."""
        if self._process.is_alive() and not self._finished:
            self._process.terminate()
        self._process.join(timeout=10)
        if self._process.is_alive():  # a finished worker that hangs in its teardown
            self._process.terminate()
            self._process.join(timeout=10)
        self._close_queues()

    def _close_queues(self) -> None:
        for channel in (self._poses, self._events):
            channel.cancel_join_thread()  # a worker killed mid-message must not hang us
            channel.close()

    def _file(self, position: int) -> Path:
        return self.folder / f"mos_{position:06d}.npy"

    def _drain(self, block: bool, timeout_returns: bool = False) -> None:
        """Take the worker's events: all that are there (``block`` False), or the next one
        (``block``; with ``timeout_returns`` also after POLL_S without one)."""
        while True:
            try:
                event = self._events.get(timeout=POLL_S) if block else self._events.get_nowait()
            except queue.Empty:
                if block and not self._process.is_alive() and self._events.empty():
                    raise RuntimeError(
                        f"the labeler process died (exit code "
                        f"{self._process.exitcode}) before labelling every scan"
                    ) from None
                if block and not timeout_returns:
                    continue
                return
            kind, payload = event
            if kind == "ready":
                self._ready.add(payload)
            elif kind == "labelled":
                self.seconds.update(payload)
                self._labelled = True
            elif kind == "cast":
                self.seconds.update(payload["seconds"])
                self._cast = payload["path"]
            elif kind == "picture":
                self.seconds.update(payload["seconds"])
                self._drawing -= 1
            else:
                _raise(payload)
            if block:
                return


def _raise(payload: dict) -> None:
    logger.debug("labeler process traceback:\n%s", payload["traceback"])
    if payload["type"] == "DataError":
        raise DataError(payload["path"], payload["problem"], payload["frame"])
    raise RuntimeError(f"labeler process: {payload['type']}: {payload['message']}")
