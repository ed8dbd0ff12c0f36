"""Which input points each scan kept, so that per-point outputs line up with the input files.

A reader drops points it cannot map (NaN/inf coordinates) and marks the others in
``Scan.kept``. The build writes ``labels/NNNNNN.label`` long after the scan was read, so the
masks of the scans that lost points wait on disk (bit-packed, in the work folder) rather than
in memory: a drive of organized clouds loses points in every scan.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.scan import Scan, per_input_point


class KeptPoints:
    """The ``kept`` masks of a build's scans, stored under ``folder``."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.dropped = 0  # points dropped over all scans (reported)
        self.points = 0  # input points read, over all scans (reported, beside the map's)
        self._sizes: dict[int, int] = {}  # scan index -> input points, for scans with drops

    def add(self, scan: Scan) -> None:
        self.points += len(scan.points)
        if scan.kept is None:
            return
        self.folder.mkdir(parents=True, exist_ok=True)
        np.save(self.folder / f"{scan.index:06d}.npy", np.packbits(scan.kept))
        self._sizes[scan.index] = len(scan.kept)
        self.dropped += len(scan.kept) - len(scan.points)

    def per_input_point(self, index: int, values: np.ndarray, fill=0) -> np.ndarray:
        """``values`` of scan ``index``'s kept points, one entry per input point (``fill``)."""
        size = self._sizes.get(index)
        if size is None:
            return values
        kept = np.unpackbits(np.load(self.folder / f"{index:06d}.npy"), count=size).astype(bool)
        return per_input_point(values, kept, fill)
