"""Causal window labels for the online mapper: a scan's belief from windows that end at or
after it, never from a scan that has not come yet.

``CausalLabels.push(scan, pose)`` keeps the last F scans. Every ``stride``-th scan (and with
stride 1 every scan) ends a window that MambaMOS predicts: the scans of that window that had
no belief yet are settled with their prediction in it (the first window that holds them, the
one that ends nearest after them). With stride 1 each scan is settled by the window that ends
at it; with stride k the k-1 scans before a window end wait for it (at most k-1 scans of
latency), as the batch stride has each scan fused from fewer windows.

With ``background`` the windows are predicted in a thread of their own (torch and the numba
kernels release the GIL, so it runs on the other core while the caller registers and
integrates the next scans): ``push`` returns the windows finished by then, in order, and waits
only when ``max_pending`` windows are still in flight. ``flush()`` waits for the windows asked
so far; ``finish()`` also predicts the window ending at the newest scan for the scans still
waiting. Labelers without windows (oracle, none) settle every scan at once.
"""

from __future__ import annotations

from collections import deque
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from staticmap.labelers.base import LabelerProtocol
from staticmap.labelers.fusion import logit
from staticmap.scan import Scan

Settled = list[tuple[Scan, np.ndarray]]


@dataclass
class _Asked:
    """A window in flight: its future probabilities, its scans (newest first), the scans it
    settles."""

    future: Future
    scans: list[Scan]
    waiting: list[int]


class CausalLabels:
    """Moving log-odds per scan from the windows that end at or after it (see the module)."""

    def __init__(
        self,
        labeler: LabelerProtocol,
        window: int = 1,
        stride: int = 1,
        background: bool = False,
        max_pending: int = 2,
        remote=None,
    ):
        """``background``: windows predicted beside the caller, in a thread, or by ``remote``
        (``submit(scans, poses)`` -> a Future of the probabilities, ``ready``, ``shutdown``:
        the online mapper's network process, ``pipeline.online_network``)."""
        if not 1 <= stride <= window:
            raise ValueError(f"stride {stride} must be between 1 and the window {window}")
        self.labeler, self.window, self.stride = labeler, window, stride
        self.windowed = hasattr(labeler, "predict")  # MambaMOS; oracle and none label per scan
        self.max_pending = max_pending
        self._executor = self._remote = None
        if background and self.windowed and remote is not None:
            self._remote = remote
        elif background and self.windowed:
            self._executor = ThreadPoolExecutor(1, thread_name_prefix="mos")
        self._buffer: deque[tuple[Scan, np.ndarray]] = deque(maxlen=window)
        self._waiting: list[int] = []  # scans pushed, in no window asked yet
        # windows asked, oldest first: (the future or its result, the scans it settles)
        self._asked: deque[tuple[_Asked | Settled, int]] = deque()
        self._pushed = 0
        self.predicted = 0  # windows asked so far

    @property
    def waiting(self) -> int:
        """Scans pushed whose belief has not come yet (in no window, or in one in flight)."""
        return len(self._waiting) + sum(count for _, count in self._asked)

    def push(self, scan: Scan, pose: np.ndarray) -> Settled:
        """Add the newest scan; returns ``(scan, log_odds)`` of the scans settled since the
        last call, oldest first."""
        if not self.windowed:
            return list(self.labeler.label([(scan, pose)]))
        self._buffer.append((scan, np.asarray(pose, np.float64)))
        self._waiting.append(scan.index)
        self._pushed += 1
        if self._pushed % self.stride == 0:
            self._ask()
        return self._collect(wait=False)

    def flush(self) -> Settled:
        """Every window asked so far, waited for."""
        return self._collect(wait=True)

    def finish(self) -> Settled:
        """``flush`` after asking the window that ends at the newest scan for the scans still
        waiting (none: nothing more is asked)."""
        if self.windowed and self._waiting:
            self._ask()
        return self._collect(wait=True)

    def ready(self, timeout: float | None = None) -> bool:
        """Wait until the windows' process has loaded its labeler (True at once without one)."""
        return True if self._remote is None else self._remote.ready(timeout)

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None
        if self._remote is not None:
            self._remote.shutdown()
            self._remote = None

    def _ask(self) -> None:
        newest_first = list(self._buffer)[::-1]
        scans = [scan for scan, _ in newest_first]
        poses = np.stack([pose for _, pose in newest_first])
        waiting, self._waiting = self._waiting, []
        self.predicted += 1
        if self._executor is None and self._remote is None:
            probabilities = self.labeler.predict(scans, poses)
            self._asked.append((self._settled(probabilities, scans, waiting), len(waiting)))
            return
        in_flight = [item for item, _ in self._asked if isinstance(item, _Asked)]
        if len(in_flight) >= self.max_pending:
            in_flight[0].future.result()  # back-pressure: the network cannot fall further behind
        if self._remote is not None:
            future = self._remote.submit(scans, poses)
        else:
            future = self._executor.submit(self.labeler.predict, scans, poses)
        self._asked.append((_Asked(future, scans, waiting), len(waiting)))

    def _settled(self, probabilities, scans: list[Scan], waiting: list[int]) -> Settled:
        if len(probabilities) != len(scans):
            raise ValueError(f"predictor gave {len(probabilities)} outputs for {len(scans)} scans")
        by_index = {scan.index: (scan, p) for scan, p in zip(scans, probabilities)}
        return [(by_index[i][0], logit(by_index[i][1])) for i in waiting]

    def _collect(self, wait: bool) -> Settled:
        settled: Settled = []
        while self._asked:
            item = self._asked[0][0]
            if isinstance(item, _Asked):
                if not wait and not item.future.done():
                    break
                # a predictor's error surfaces here
                item = self._settled(item.future.result(), item.scans, item.waiting)
            self._asked.popleft()
            settled.extend(item)
        return settled
