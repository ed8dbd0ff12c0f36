"""The MambaMOS labeler: sliding windows of F scans through the network, fused in log-odds.

Each window (the current scan and its F-1 predecessors, put into the current scan's frame with
the odometry poses) is voxelized as the network was trained (``mambamos.data.window_to_point``);
every raw point takes the softmax of its voxel, and its moving probability is the 'moving'
class. A scan is in up to F windows; ``sliding_window_labels`` fuses them in log-odds.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Iterable, Iterator, Sequence

import numpy as np

from staticmap.errors import DataError
from staticmap.labelers.base import LabelerConfig
from staticmap.labelers.window import sliding_window_labels
from staticmap.scan import Scan

logger = logging.getLogger(__name__)
MOVING_CLASS = 3  # mambamos classes: 0 unlabeled, 1 static, 2 movable, 3 moving


class MambaMOSLabeler:
    """Moving beliefs from MambaMOS weights over windows of ``config.window`` scans."""

    name = "mambamos"
    needs_labels = False

    def __init__(self, config: LabelerConfig):
        if config.weights is None:
            raise NotImplementedError(
                "the default MambaMOS weights land with issue 5; pass --weights PATH (a mambamos "
                "checkpoint or an official model_best.pth), or use --labeler oracle / none")
        self.model = _load_model(Path(config.weights))
        self.window = min(config.window, self.model.config.num_scans)
        if self.window < config.window:
            logger.warning("window %d > the %d scans the weights were trained on; using %d",
                           config.window, self.model.config.num_scans, self.window)

    def label(self, scans: Iterable[tuple[Scan, np.ndarray]]) -> Iterator[tuple[Scan, np.ndarray]]:
        return sliding_window_labels(scans, self.window, self.predict)

    def predict(self, window: Sequence[Scan], poses: np.ndarray) -> list[np.ndarray]:
        """Moving probabilities of every point of every scan of a window (oldest first)."""
        import torch

        from mambamos.data import scans_to_current_frame, window_to_point

        newest_first = list(window)[::-1]
        points = scans_to_current_frame(newest_first, list(poses[::-1]))
        point, inverse = window_to_point(points, [s.intensity for s in newest_first],
                                         grid_size=self.model.config.grid_size,
                                         num_scans=self.model.config.num_scans)
        with torch.no_grad():
            probabilities = torch.softmax(self.model(point), dim=1)[:, MOVING_CLASS]
        per_point = probabilities[inverse].numpy().astype(np.float32)
        parts = np.split(per_point, np.cumsum([len(s) for s in newest_first])[:-1])
        return parts[::-1]


def _load_model(path: Path):
    try:
        from mambamos.checkpoint import load_model
    except ImportError as error:
        raise NotImplementedError(f"the mambamos package is not importable ({error})") from None
    if not path.is_file():
        raise DataError(path, "no such MambaMOS weights file")
    return load_model(path)
