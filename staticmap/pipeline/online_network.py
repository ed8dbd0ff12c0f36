"""MambaMOS windows predicted in a process of their own (the online mapper's network; the
``remote`` of ``labelers.causal.CausalLabels``).

In a thread beside the mapper the network waited for the GIL: the mapper's compiled kernels
(the ray cast, the voxel index) hold it for their whole call, and the thread needs it between
each of the network's ~1,000 torch calls a window, so a window took 2.2-3.1 s on a 64-beam
simulated drive where it takes well under 1 s alone. A spawned process has its own GIL: the
window's scans go over a pipe (a few MB), the probabilities come back. ``WindowProcess.submit``
has ``ThreadPoolExecutor.submit``'s contract for ``predict(scans, poses)``.
"""

from __future__ import annotations

import ctypes
import multiprocessing
from concurrent.futures import Future, ProcessPoolExecutor

import numpy as np

from staticmap.blas import one_blas_thread_env
from staticmap.labelers.config import LabelerConfig
from staticmap.pipeline.spawn_main import main_script_hidden
from staticmap.scan import Scan

_labeler = None  # the child's, made once by ``_start``


def _start(config: LabelerConfig) -> None:
    global _labeler
    from staticmap.labelers.base import make_labeler

    _labeler = make_labeler(config)


def _ready() -> bool:
    return _labeler is not None


def _predict(scans: list[Scan], poses: np.ndarray) -> list[np.ndarray]:
    probabilities = [np.asarray(p, np.float32) for p in _labeler.predict(scans, poses)]
    _trim()
    return probabilities


def _trim() -> None:
    """Give the heap's free pages back (glibc): a window's tensors differ in size from the
    last one's, and the freed ones stayed in the process's arenas (without it the process
    grew from 1,157 to 1,235 MB over a minute of the 1,000-scan simulated drive)."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        pass


class WindowProcess:
    """One spawned process holding the labeler of ``config``; started (and its weights
    loaded) at once, while the first scans come."""

    def __init__(self, config: LabelerConfig):
        context = multiprocessing.get_context("spawn")  # no forked torch
        with one_blas_thread_env(), main_script_hidden((config,)):
            self._executor = ProcessPoolExecutor(
                1, mp_context=context, initializer=_start, initargs=(config,)
            )
            self._started = self._executor.submit(_ready)  # spawns the process now

    def ready(self, timeout: float | None = None) -> bool:
        """Wait until the process has its labeler (weights loaded); False on ``timeout``."""
        try:
            return bool(self._started.result(timeout=timeout))
        except TimeoutError:
            return False

    def submit(self, scans: list[Scan], poses: np.ndarray) -> Future:
        """The window's probabilities (one array per scan, in order), later."""
        light = [
            Scan(s.points, s.index, s.timestamp, intensity=s.intensity, times=s.times)
            for s in scans
        ]
        return self._executor.submit(_predict, light, np.asarray(poses, np.float64))

    def shutdown(self, wait: bool = True) -> None:
        self._executor.shutdown(wait=wait, cancel_futures=True)
