"""The MambaMOS labeler: sliding windows of F scans through the network, fused in log-odds."""

from __future__ import annotations

from typing import Iterable, Iterator

import numpy as np

from staticmap.labelers.base import LabelerConfig
from staticmap.labelers.window import sliding_window_labels
from staticmap.scan import Scan


class MambaMOSLabeler:
    """Moving beliefs from MambaMOS (``mambamos`` package) over windows of ``config.window``."""

    name = "mambamos"
    needs_labels = False

    def __init__(self, config: LabelerConfig):
        self.config = config
        self._predict = _load_predictor(config)

    def label(self, scans: Iterable[tuple[Scan, np.ndarray]]) -> Iterator[tuple[Scan, np.ndarray]]:
        return sliding_window_labels(scans, self.config.window, self._predict)


def _load_predictor(config: LabelerConfig):
    try:
        from mambamos.predict import load_predictor  # type: ignore[import-not-found]
    except ImportError:
        raise NotImplementedError(
            "the MambaMOS labeler needs mambamos.predict (the network lands with issue 5, its "
            "default weights later); use --labeler oracle or --labeler none for now"
        ) from None
    return load_predictor(config.weights, window=config.window)
