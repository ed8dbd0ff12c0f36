"""The map's decision: per point (``MapResult``) or streamed scan by scan (``StreamedMap``).

A long drive's raw map does not fit in memory at once, so the build reads it back from the
per-scan store one scan at a time: every consumer (report counts, PLY, metrics, picture) takes
``map_chunks(result)``, which is the map itself for a ``MapResult`` and its scans for a
``StreamedMap``. Both give the same points in the same order (scan by scan, input order).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass

import numpy as np


@dataclass
class MapResult:
    """The raw map (every kept point) and which of its points are judged moving."""

    points: np.ndarray  # (M, 3) float32 world
    intensity: np.ndarray  # (M,) float32
    moving: np.ndarray  # (M,) bool: left out of the static map
    moving_gt: np.ndarray  # (M,) bool ground truth (all False without labels)
    void: np.ndarray  # (M,) bool: the point's voxel is seen free (a free-space conflict)
    voxels: int
    mos: np.ndarray | None = None  # (M,) bool: the labeler judged it moving (before the guard)
    guarded: np.ndarray | None = None  # (M,) bool: in a voxel the persistence guard protects
    held_out_void: np.ndarray | None = None  # (M,) bool: held-out scans see its voxel through
    held_out_scans: int = 0  # scans whose rays only counted, never removed
    voxel: np.ndarray | None = None  # (M,) int64 voxel id of each point (streamed chunks)

    @property
    def static(self) -> np.ndarray:
        return ~self.moving


class StreamedMap:
    """The map as per-scan ``MapResult`` chunks read back from disk on each ``chunks()``."""

    def __init__(
        self,
        chunks: Callable[[], Iterator[MapResult]],
        voxels: int,
        held_out_scans: int,
        raw_points: int | None = None,
    ):
        self._chunks = chunks
        self.voxels = voxels
        self.held_out_scans = held_out_scans
        self.raw_points = raw_points  # the points of every chunk, where known before a pass
        self.counts: dict | None = None  # ``map_counts``, once counted

    def chunks(self) -> Iterator[MapResult]:
        return self._chunks()

    def materialize(self) -> MapResult:
        """The whole map in memory (small maps, tests): the chunks concatenated."""
        return concatenate(list(self.chunks()), self.voxels, self.held_out_scans)


def map_chunks(result: MapResult | StreamedMap) -> Iterable[MapResult]:
    return result.chunks() if isinstance(result, StreamedMap) else [result]


def map_sizes(result: MapResult | StreamedMap) -> tuple[int, int]:
    """(raw points, static points)."""
    counts = map_counts(result)
    return counts["raw_points"], counts["static_points"]


def static_points(result: MapResult | StreamedMap) -> np.ndarray:
    """(S, 3) float32: the static map's points (12 bytes each, the only per-point copy)."""
    parts = [chunk.points[chunk.static] for chunk in map_chunks(result)]
    return np.concatenate(parts) if parts else np.empty((0, 3), np.float32)


def map_counts(result: MapResult | StreamedMap) -> dict:
    """The map's point counts (the report's), summed over its chunks: one pass over a streamed
    map, done once (the counts are kept: the store may be gone when the report is made)."""
    if isinstance(result, StreamedMap) and result.counts is not None:
        return dict(result.counts)
    totals: dict = {}
    for chunk in map_chunks(result):
        _add_counts(totals, chunk)
    return _counted(result, totals)


def counted_chunks(result: MapResult | StreamedMap) -> Iterable[MapResult]:
    """``map_chunks``, counted on the way when the counts are not known yet: a consumer's pass
    that also does ``map_counts``'s (which then reads nothing)."""
    if not isinstance(result, StreamedMap) or result.counts is not None:
        yield from map_chunks(result)
        return
    totals: dict = {}
    for chunk in result.chunks():
        _add_counts(totals, chunk)
        yield chunk
    _counted(result, totals)


def _add_counts(totals: dict, chunk: MapResult) -> None:
    counts = {
        "raw_points": len(chunk.points),
        "static_points": int(chunk.static.sum()),
        "removed_points": int(chunk.moving.sum()),
        **removal_evidence(chunk),
        **held_out_estimate(chunk),
        "free_space_conflicts_before": int(chunk.void.sum()),
    }
    for key, value in counts.items():  # None: no scan held out, in every chunk
        totals[key] = None if value is None else totals.get(key, 0) + value


def _counted(result: MapResult | StreamedMap, totals: dict) -> dict:
    """The summed counts completed (kept on a streamed map)."""
    totals["held_out_scans"] = result.held_out_scans
    for key in ("held_out_ghosts_before", "held_out_ghosts_after"):
        totals.setdefault(key, None)
    for key in (
        "raw_points",
        "static_points",
        "removed_points",
        *EVIDENCE_ROWS,
        "free_space_conflicts_before",
    ):
        totals.setdefault(key, 0)
    if isinstance(result, StreamedMap):
        result.counts = dict(totals)
    return totals


EVIDENCE_ROWS = (
    "removed_by_mos_only",
    "removed_by_free_space_only",
    "removed_by_both",
    "guard_kept_against_mos",
)
HELD_OUT_SOURCE = "held-out scans' rays (no labels; rays the removal did not use)"


def removal_evidence(result: MapResult) -> dict[str, int]:
    """Removed points by the evidence that removed them, and the points the guard kept."""
    n = len(result.points)
    mos = np.zeros(n, bool) if result.mos is None else result.mos
    guarded = np.zeros(n, bool) if result.guarded is None else result.guarded
    by_mos = mos & ~guarded & result.moving  # MOS evidence the guard let through
    return {
        "removed_by_mos_only": int((by_mos & ~result.void).sum()),
        "removed_by_free_space_only": int((result.void & ~by_mos).sum()),
        "removed_by_both": int((by_mos & result.void).sum()),
        "guard_kept_against_mos": int((mos & guarded & result.static).sum()),
    }


def held_out_estimate(result: MapResult) -> dict:
    """Raw and kept points whose voxels the held-out scans see through (None: none held out)."""
    if result.held_out_void is None:
        return {
            "held_out_scans": result.held_out_scans,
            "held_out_ghosts_before": None,
            "held_out_ghosts_after": None,
        }
    return {
        "held_out_scans": result.held_out_scans,
        "held_out_ghosts_before": int(result.held_out_void.sum()),
        "held_out_ghosts_after": int((result.held_out_void & result.static).sum()),
    }


def concatenate(chunks: list[MapResult], voxels: int, held_out_scans: int) -> MapResult:
    def join(name: str, shape=(0,), dtype=bool):
        values = [getattr(c, name) for c in chunks]
        if any(v is None for v in values):
            return None
        return np.concatenate(values) if values else np.empty(shape, dtype)

    return MapResult(
        points=join("points", (0, 3), np.float32),
        intensity=join("intensity", dtype=np.float32),
        moving=join("moving"),
        moving_gt=join("moving_gt"),
        void=join("void"),
        voxels=voxels,
        mos=join("mos"),
        guarded=join("guarded"),
        held_out_void=join("held_out_void") if held_out_scans else None,
        held_out_scans=held_out_scans,
        voxel=join("voxel", dtype=np.int64),
    )
