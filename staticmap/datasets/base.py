"""What every reader shares: lazy indexing, iteration, the NaN/inf drop, pose-count checks."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Iterator

import numpy as np

from staticmap.errors import DataError
from staticmap.io import kitti
from staticmap.scan import DEFAULT_SCAN_PERIOD_S, Scan

log = logging.getLogger(__name__)


class ScanSequence:
    """Base of the readers: subclasses set ``format``, ``path``, ``poses`` and implement
    ``__len__`` and ``_read(index)``; a scan is read from disk only when it is indexed."""

    format: str = "unknown"
    path: Path
    poses: np.ndarray | None = None
    timestamps: np.ndarray

    def __len__(self) -> int:
        raise NotImplementedError("a reader must say how many scans it has")

    def _read(self, index: int) -> Scan:
        raise NotImplementedError("a reader must implement _read(index)")

    def __getitem__(self, index: int) -> Scan:
        n = len(self)
        if not isinstance(index, (int, np.integer)):
            raise TypeError(f"scan index must be an integer, not {type(index).__name__}")
        if index < 0:
            index += n
        if not 0 <= index < n:
            raise IndexError(f"scan {index} out of range for a sequence of {n} scans")
        return self._read(int(index))

    def __iter__(self) -> Iterator[Scan]:
        for index in range(len(self)):
            yield self._read(index)

    @property
    def has_labels(self) -> bool:
        return False

    def __repr__(self) -> str:
        return (
            f"{type(self).__name__}({str(self.path)!r}, scans={len(self)}, format={self.format!r})"
        )


def scan_files(folder: Path, suffix: str) -> list[Path]:
    """Files of one suffix, sorted by name, without hidden (temporary) files.

    Only regular files are scans: reading a FIFO (or a device) named like one would block
    forever, so such an entry is an error naming it (skipping it would shift the frames)."""
    files = sorted(p for p in folder.glob(f"*{suffix}") if not p.name.startswith("."))
    for frame, path in enumerate(files):
        if not path.is_file():
            kind = "a folder" if path.is_dir() else "a FIFO, socket or device"
            raise DataError(
                path, f"not a regular file ({kind}): only regular files are scans", frame
            )
    return files


def default_timestamps(count: int) -> np.ndarray:
    return np.arange(count, dtype=np.float64) * DEFAULT_SCAN_PERIOD_S


def read_optional_times(folder: Path, scans: int) -> np.ndarray:
    """``folder/times.txt`` (one time per scan, checked), else the default scan period."""
    times_path = folder / "times.txt"
    if not times_path.exists():
        return default_timestamps(scans)
    return check_count(times_path, kitti.read_times(times_path), scans, "timestamps")


def check_count(path: Path, values: np.ndarray, scans: int, what: str) -> np.ndarray:
    """``values`` must have one row per scan: fewer raises, more is cut with a warning."""
    if len(values) < scans:
        raise DataError(path, f"{len(values)} {what} for {scans} scans", frame=len(values))
    if len(values) > scans:
        log.warning(
            "%s: %d %s for %d scans; using the first %d", path, len(values), what, scans, scans
        )
    return values[:scans]


def drop_non_finite(scan: Scan) -> Scan:
    """Drop points with a NaN or infinite coordinate (and their intensity, time and label).

    Documented behaviour of every reader: such points cannot be mapped, so they are removed
    with a warning that names the file and the frame rather than failing the sequence. The
    scan's ``kept`` marks the points kept among the file's, so that per-point outputs (labels)
    still have one entry per input point.
    """
    finite = np.isfinite(scan.points).all(axis=1)
    if finite.all():
        return scan
    log.warning(
        "%s: frame %d: dropped %d of %d points with NaN/inf coordinates",
        scan.source,
        scan.index,
        int((~finite).sum()),
        scan.input_points,
    )
    kept = finite if scan.kept is None else _compose(scan.kept, finite)
    selected = scan.select(finite)
    selected.kept = kept
    return selected


def _compose(kept: np.ndarray, then: np.ndarray) -> np.ndarray:
    """The mask over the file of keeping ``then`` among the points ``kept`` marks."""
    both = kept.copy()
    both[kept] = then
    return both
