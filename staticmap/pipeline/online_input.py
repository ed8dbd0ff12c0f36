"""The online mapper's input checks: one scan's arrays, its time and its pose, with errors
that name the scan and what is wrong."""

from __future__ import annotations

import numpy as np

from staticmap.errors import DataError
from staticmap.scan import DEFAULT_SCAN_PERIOD_S, check_poses


def checked_points(points, index: int) -> np.ndarray:
    """(N, 3) float32 finite points, or DataError."""
    array = np.asarray(points)
    if array.ndim != 2 or array.shape[1] != 3:
        raise DataError(None, f"points have shape {array.shape}, expected (N, 3)", index)
    if not np.issubdtype(array.dtype, np.number):
        raise DataError(None, f"points have dtype {array.dtype}, expected numbers", index)
    bad = ~np.isfinite(array).all(axis=1)
    if bad.any():
        raise DataError(
            None,
            f"{int(bad.sum())} of {len(array)} points have NaN or inf coordinates "
            f"(the first is point {int(np.argmax(bad))}); drop them before add()",
            index,
        )
    return np.ascontiguousarray(array, np.float32)


def checked_column(values, count: int, name: str, index: int, dtype) -> np.ndarray | None:
    """A per-point column of ``count`` entries (None stays None), or DataError."""
    if values is None:
        return None
    array = np.asarray(values).reshape(-1) if np.ndim(values) else np.asarray([values])
    if len(array) != count:
        raise DataError(None, f"{name} has {len(array)} entries for {count} points", index)
    return np.ascontiguousarray(array, dtype)


def checked_time(timestamp, last: float | None, index: int) -> float:
    """The scan's time in seconds: ``last`` plus one scan period when None; it must be finite
    and later than the last scan's."""
    if timestamp is None:
        return 0.0 if last is None else last + DEFAULT_SCAN_PERIOD_S
    value = float(timestamp)
    if not np.isfinite(value):
        raise DataError(None, f"timestamp {timestamp!r} is not finite", index)
    if last is not None and value <= last:
        raise DataError(
            None, f"timestamp {value:.6f} s goes back: the last scan was at {last:.6f} s", index
        )
    return value


def checked_pose(pose, given_before: bool | None, index: int) -> np.ndarray | None:
    """A (4, 4) rigid transform or None; every scan has a pose or none has."""
    if given_before is not None and (pose is not None) != given_before:
        had = "had a pose" if given_before else "had none"
        raise DataError(
            None, f"the earlier scans {had}: give a pose with every scan or none", index
        )
    if pose is None:
        return None
    array = np.asarray(pose, np.float64)
    if array.shape != (4, 4):
        raise DataError(None, f"pose has shape {array.shape}, expected (4, 4)", index)
    return check_poses(None, array[None], index)[0]
