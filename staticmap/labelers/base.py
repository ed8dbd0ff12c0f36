"""The labeler interface and the factory that picks a labeler by name."""

from __future__ import annotations

from typing import Iterable, Iterator, Protocol, runtime_checkable

import numpy as np

from staticmap.labelers.config import LabelerConfig
from staticmap.scan import Scan


@runtime_checkable
class LabelerProtocol(Protocol):
    """Turns a stream of posed scans into per-point moving log-odds, one scan out per scan in."""

    name: str
    needs_labels: bool

    def label(self, scans: Iterable[tuple[Scan, np.ndarray]]) -> Iterator[tuple[Scan, np.ndarray]]:
        """Yield ``(scan, log_odds)`` for every ``(scan, pose)`` in order; log_odds (N,) float32."""
        ...


def make_labeler(config: LabelerConfig) -> LabelerProtocol:
    """The labeler named by ``config.name``."""
    if config.name == "oracle":
        from staticmap.labelers.simple import OracleLabeler

        return OracleLabeler(config.oracle_confidence)
    if config.name == "none":
        from staticmap.labelers.simple import NoLabeler

        return NoLabeler()
    from staticmap.labelers.mambamos import MambaMOSLabeler

    return MambaMOSLabeler(config)
