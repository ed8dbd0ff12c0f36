"""Binary Bayes filter in log-odds: fuse the predictions a scan gets in several windows.

With a prior of 0.5 the posterior log-odds of a point is the sum of the log-odds of every
prediction it received (4DMOS fuses its sliding-window predictions this way).
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-4


def logit(p: np.ndarray) -> np.ndarray:
    p = np.clip(np.asarray(p, dtype=np.float64), _EPS, 1.0 - _EPS)
    return np.log(p / (1.0 - p)).astype(np.float32)


def probability(log_odds: np.ndarray) -> np.ndarray:
    return (1.0 / (1.0 + np.exp(-np.asarray(log_odds, dtype=np.float64)))).astype(np.float32)


class LogOddsFusion:
    """Per-scan accumulators of moving log-odds; a scan leaves when all its windows are in."""

    def __init__(self, prior: float = 0.5):
        self.prior_log_odds = float(logit(np.array([prior]))[0])
        self._sums: dict[int, np.ndarray] = {}

    def add(self, scan_index: int, probabilities: np.ndarray) -> None:
        """Fuse one prediction (moving probabilities for every point of the scan)."""
        update = logit(probabilities) - self.prior_log_odds
        if scan_index not in self._sums:
            self._sums[scan_index] = np.full(len(update), self.prior_log_odds, np.float32)
        if len(update) != len(self._sums[scan_index]):
            raise ValueError(
                f"scan {scan_index}: {len(update)} predictions for "
                f"{len(self._sums[scan_index])} points"
            )
        self._sums[scan_index] += update

    def pop(self, scan_index: int) -> np.ndarray:
        """The fused log-odds of a scan; its accumulator is freed."""
        return self._sums.pop(scan_index)

    def __len__(self) -> int:
        return len(self._sums)
