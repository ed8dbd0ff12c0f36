"""Sliding windows of F scans: every scan is predicted in up to F windows, fused in log-odds.

With a stride k only every k-th window is predicted (those ending at scans k-1, 2k-1, ...,
and the one ending at the last scan), so each scan is still seen in about F/k windows, from
as many viewpoints in time, at 1/k of the network's cost.
"""

from __future__ import annotations

from collections import deque
from typing import Callable, Iterable, Iterator, Sequence

import numpy as np

from staticmap.labelers.fusion import LogOddsFusion
from staticmap.scan import Scan

# predict(scans, poses) -> one (N_i,) moving-probability array per scan of the window. Windows
# run newest first (scan 0 is the current one), as mambamos takes them.
WindowPredictor = Callable[[Sequence[Scan], np.ndarray], list]


def sliding_window_labels(
    scans: Iterable[tuple[Scan, np.ndarray]],
    window: int,
    predict: WindowPredictor,
    stride: int = 1,
) -> Iterator[tuple[Scan, np.ndarray]]:
    """Yield ``(scan, fused log-odds)`` in order, each scan once all its windows were predicted.

    The window ending at scan t holds scans t-F+1..t (fewer at the start); ``predict`` returns
    moving probabilities for all of them, and each prediction is fused into that scan's belief.
    Windows end at every ``stride``-th scan (t = stride - 1, 2 stride - 1, ...) and at the last
    one; ``stride`` 1 predicts every window.
    """
    if not 1 <= stride <= window:
        raise ValueError(
            f"stride {stride} must be between 1 and the window {window}: a larger "
            "stride leaves scans in no window"
        )
    fusion = LogOddsFusion()
    buffer: deque[tuple[Scan, np.ndarray]] = deque()
    position = -1  # of the newest scan in the stream
    predicted = True  # whether the window ending at the newest scan was predicted
    for scan, pose in scans:
        position += 1
        buffer.append((scan, np.asarray(pose, dtype=np.float64)))
        predicted = (position + 1) % stride == 0
        if predicted:
            _predict_into(fusion, list(buffer), predict)
        if len(buffer) == window:  # among any F consecutive ends one is predicted
            done, _ = buffer.popleft()
            yield done, fusion.pop(done.index)
    if not predicted:  # the last scans need the window ending at the last one
        _predict_into(fusion, list(buffer), predict)
    # The last F-1 scans were seen in fewer windows; their belief is final now.
    while buffer:
        done, _ = buffer.popleft()
        yield done, fusion.pop(done.index)


def _predict_into(fusion: LogOddsFusion, items: list, predict: WindowPredictor) -> None:
    newest_first = items[::-1]  # the buffer holds the scans oldest first
    window_scans = [scan for scan, _ in newest_first]
    poses = np.stack([pose for _, pose in newest_first])
    predictions = predict(window_scans, poses)
    if len(predictions) != len(window_scans):
        raise ValueError(f"predictor gave {len(predictions)} outputs for {len(window_scans)} scans")
    for scan, probabilities in zip(window_scans, predictions):
        fusion.add(scan.index, probabilities)
