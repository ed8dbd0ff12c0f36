"""Causal window labels for the online mapper: a scan's belief from windows that end at or
after it, never from a scan that has not come yet.

``CausalLabels.push(scan, pose)`` keeps the last F scans. Every ``stride``-th scan (and with
stride 1 every scan) ends a window that MambaMOS predicts: the scans of that window that had
no belief yet are settled with their prediction in it (the first window that holds them, the
one that ends nearest after them). With stride 1 each scan is settled by the window that ends
at it, at once; with stride k the k-1 scans before a window end wait for it (at most k-1 scans
of latency), as the batch stride has each scan fused from fewer windows.
``finish()`` predicts the window ending at the last scan for the scans still waiting.
Labelers without windows (oracle, none) settle every scan at once.
"""

from __future__ import annotations

from collections import deque

import numpy as np

from staticmap.labelers.base import LabelerProtocol
from staticmap.labelers.fusion import logit
from staticmap.scan import Scan


class CausalLabels:
    """Moving log-odds per scan from the windows that end at or after it (see the module)."""

    def __init__(self, labeler: LabelerProtocol, window: int = 1, stride: int = 1):
        if not 1 <= stride <= window:
            raise ValueError(f"stride {stride} must be between 1 and the window {window}")
        self.labeler, self.window, self.stride = labeler, window, stride
        self.windowed = hasattr(labeler, "predict")  # MambaMOS; oracle and none label per scan
        self._buffer: deque[tuple[Scan, np.ndarray]] = deque(maxlen=window)
        self._waiting: list[int] = []  # positions in the buffer's scans without a belief
        self._pushed = 0
        self.predicted = 0  # windows predicted so far

    @property
    def waiting(self) -> int:
        """Scans pushed whose belief has not come yet."""
        return len(self._waiting)

    def push(self, scan: Scan, pose: np.ndarray) -> list[tuple[Scan, np.ndarray]]:
        """Add the newest scan; returns ``(scan, log_odds)`` of the scans settled now, oldest
        first (the newest among them when its window was predicted)."""
        if not self.windowed:
            return list(self.labeler.label([(scan, pose)]))
        self._buffer.append((scan, np.asarray(pose, np.float64)))
        self._waiting.append(scan.index)
        self._pushed += 1
        if self._pushed % self.stride:
            return []
        return self._predict()

    def finish(self) -> list[tuple[Scan, np.ndarray]]:
        """The scans still waiting, settled by the window that ends at the last scan."""
        return self._predict() if self.windowed and self._waiting else []

    def _predict(self) -> list[tuple[Scan, np.ndarray]]:
        newest_first = list(self._buffer)[::-1]
        scans = [scan for scan, _ in newest_first]
        poses = np.stack([pose for _, pose in newest_first])
        probabilities = self.labeler.predict(scans, poses)
        if len(probabilities) != len(scans):
            raise ValueError(f"predictor gave {len(probabilities)} outputs for {len(scans)} scans")
        self.predicted += 1
        by_index = {scan.index: (scan, p) for scan, p in zip(scans, probabilities)}
        settled = [(by_index[i][0], logit(by_index[i][1])) for i in self._waiting]
        self._waiting = []
        return settled
