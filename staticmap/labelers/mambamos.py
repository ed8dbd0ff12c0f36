"""The MambaMOS labeler: sliding windows of F scans through the network, fused in log-odds.

Each window (the current scan and its F-1 predecessors, put into the current scan's frame with
the odometry poses) is voxelized as the network was trained (``mambamos.data.window_to_point``);
every raw point takes the softmax of its voxel, and its moving probability is the 'moving'
class. A scan is in up to F windows; ``sliding_window_labels`` fuses them in log-odds.
"""

from __future__ import annotations

import logging
from typing import Iterable, Iterator, Sequence

import numpy as np

from staticmap.errors import DataError
from staticmap.labelers.config import LabelerConfig
from staticmap.labelers.window import sliding_window_labels
from staticmap.scan import Scan

logger = logging.getLogger(__name__)


class MambaMOSLabeler:
    """Moving beliefs from MambaMOS weights over windows of ``config.window`` scans, every
    ``config.stride``-th window predicted."""

    name = "mambamos"
    needs_labels = False

    def __init__(self, config: LabelerConfig):
        import torch

        from mambamos.checkpoint import load_model
        from mambamos.weights import DEFAULT_WEIGHTS

        torch.set_num_threads(config.threads)
        device = config.device
        if device == "auto":
            device = "cuda" if torch.cuda.is_available() else "cpu"
        try:
            self.model = load_model(config.weights or DEFAULT_WEIGHTS).to(torch.device(device))
        except (RuntimeError, AssertionError) as error:  # no CUDA build, no such GPU
            raise DataError(None, f"labeler.device {config.device!r}: {error}") from None
        self.window = min(config.window, self.model.config.num_scans)
        if self.window < config.window:
            logger.warning(
                "window %d > the %d scans the weights were trained on; using %d",
                config.window,
                self.model.config.num_scans,
                self.window,
            )
        self.gate = None
        if config.gate:
            from mambamos.inference.visibility import VisibilityGate

            self.gate = VisibilityGate()
        self.stride = min(config.stride, self.window)
        if self.stride < config.stride:
            logger.warning(
                "stride %d > the window %d; using %d", config.stride, self.window, self.stride
            )

    def label(self, scans: Iterable[tuple[Scan, np.ndarray]]) -> Iterator[tuple[Scan, np.ndarray]]:
        return sliding_window_labels(scans, self.window, self.predict, self.stride)

    def predict(self, window: Sequence[Scan], poses: np.ndarray) -> list[np.ndarray]:
        """Moving probabilities of every point of every scan of a window (newest first)."""
        from mambamos.inference.predict import predict_window_moving

        moving = predict_window_moving(self.model, list(window), list(poses))
        if self.gate is None:
            return moving
        return self.gate.gate_window(moving, list(window), list(poses))


def check_weights_file(weights) -> None:
    """DataError unless ``weights`` (file or shipped name; None: the default) is a readable
    checkpoint whose entries have the right types, checked without torch (a few ms)."""
    from mambamos.weights import DEFAULT_WEIGHTS, check_weights

    check_weights(weights or DEFAULT_WEIGHTS)
