"""Labelers without a network: ground truth (oracle) and none (raw accumulation)."""

from __future__ import annotations

from typing import Iterable, Iterator

import numpy as np

from mambamos.labels import is_moving
from staticmap.errors import DataError
from staticmap.labelers.fusion import logit
from staticmap.scan import Scan


class OracleLabeler:
    """Moving where the ground-truth label is 251-259; for evaluation of the integrator."""

    name = "oracle"
    needs_labels = True

    def __init__(self, confidence: float = 0.99):
        self.moving, self.static = (float(v) for v in logit(np.array([confidence, 1 - confidence])))

    def label(self, scans: Iterable[tuple[Scan, np.ndarray]]) -> Iterator[tuple[Scan, np.ndarray]]:
        for scan, _pose in scans:
            if scan.labels is None:
                raise DataError(
                    scan.source, "the oracle labeler needs ground-truth labels", scan.index
                )
            values = np.where(is_moving(scan.labels), self.moving, self.static)
            yield scan, values.astype(np.float32)


_NEVER_MOVING = float(logit(np.array([0.0]))[0])


class NoLabeler:
    """Every point static: the map keeps everything the free-space evidence keeps."""

    name = "none"
    needs_labels = False

    def label(self, scans: Iterable[tuple[Scan, np.ndarray]]) -> Iterator[tuple[Scan, np.ndarray]]:
        for scan, _pose in scans:
            yield scan, np.full(len(scan), _NEVER_MOVING, np.float32)
