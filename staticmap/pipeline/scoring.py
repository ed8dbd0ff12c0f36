"""Ground-truth scoring of a streamed map without a k-d tree over all its points.

``staticmap.metrics.score_map`` asks, for every ground-truth point, whether an output point lies
within the tolerance (0.05 m), with a k-d tree over the output map: about 45 bytes a map point
(a float64 copy, the tree's index and nodes). Here the static map's points are grouped by the
map's own voxels: when the tolerance is at most half a voxel, every point within it lies in the
query's voxel or in the next one along each axis on the side of the voxel the query lies in, so
8 voxels hold every candidate. The distances are the tree's (float64, the same sums), so the
scores are ``score_map``'s exactly.

Memory follows one xy area of the voxel index (51.2 m), not the map: one pass over the map
appends each static point (with its voxel id) to the file of its area and of the neighbour
areas within two voxels (the candidates of a query lie within one voxel of its area; a float32
point within one more of its voxel), one pass over the ground truth appends each query to its
voxel's area; then each area is scored with its own points and queries.

In the build the ground truth is the scans' own points, and the static map is made of them: a
point the map kept static is 0 m from itself, so only the others (moving, over the voxel cap:
5 % of a simulated drive's points) are looked up (``scan_truth``).
"""

from __future__ import annotations

import logging
import os
import tempfile
import threading
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable, Iterable, Iterator

import numpy as np

from staticmap.integrator.areas import AREA_BITS
from staticmap.integrator.result import StreamedMap, map_chunks, static_points
from staticmap.metrics import TOLERANCE, GhostScores, score_map
from staticmap.pipeline.area_spill import AreaSpill, area_codes
from staticmap.pipeline.buckets import StaticBuckets

logger = logging.getLogger(__name__)

# The scoring runs last, when the labeler process has drawn the picture and left its core.
SCORING_THREADS = min(
    2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1
)


def scan_truth(integrator, labelled: set[int]) -> Iterator[tuple[np.ndarray, ...]]:
    """(points, moving ground truth, in the static map) of every labelled scan of a build's
    ``integrator`` (a ``VoxelMapIntegrator``): the third flag marks the points the static map
    holds themselves (kept under the cap and judged static), as ``streamed()`` decides them."""
    for index, data in integrator.scan_data():
        if index not in labelled:
            continue
        kept = data["kept"]
        in_map = np.zeros(len(data["points"]), bool)
        in_map[kept] = ~integrator.scan_moving(data, kept)
        yield data["points"], data["moving_gt"], in_map


MAP_RECORD = np.dtype([("point", "<f4", (3,)), ("voxel", "<i4")])  # 16 bytes on disk
QUERY_RECORD = np.dtype([("point", "<f8", (3,)), ("dynamic", "u1")])
# A static point is spilled to the areas within this many voxels of its own: a query's
# candidates lie within one voxel of the query's area, and the float32 point's voxel within
# one of the voxel the map gave it (from the float64 point)
HALO_VOXELS = 2
# Queries looked up at once: a query pairs with every static point of up to 8 voxels (tens at
# the default cap), and each pair costs about 80 bytes of temporaries; an area holds millions
# of queries (a stop: every scan's). 65,536 at a time, read from the area's file as they go
# (a scan's share, as before the areas): tens of MB
QUERY_BATCH = 65_536


def score_streamed(
    result: StreamedMap,
    index,
    voxel_size: float,
    gt_chunks: Iterable[tuple[np.ndarray, ...]],
    tolerance: float = TOLERANCE,
    work_dir: str | Path | None = None,
    area_bits: int | None = None,
) -> GhostScores:
    """``score_map`` of the static map of ``result`` against ground truth, area by area.

    A chunk is (points, dynamic flags) or (points, dynamic flags, in the static map): points
    flagged as themselves in the static map are within the tolerance without a look-up.
    ``index`` maps voxel keys to the map's ids; the areas are ``2**area_bits`` voxels wide
    (default: the index's ``bits``, an ``AreaIndex``'s, else 51.2 m at 0.1 m voxels). The spill
    files go to a temporary folder in ``work_dir`` (the build's work folder; default the
    system's). The k-d tree fallback (tolerance over half a voxel) holds the whole map."""
    if tolerance > voxel_size / 2:  # candidates beyond the 8 voxels: the k-d tree
        return score_map(
            static_points(result), (chunk[:2] for chunk in gt_chunks), tolerance, workers=-1
        )
    bits = area_bits if area_bits is not None else getattr(index, "bits", AREA_BITS)
    if work_dir is not None:
        Path(work_dir).mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="scoring-", dir=work_dir) as folder:
        static = AreaSpill(Path(folder) / "map", MAP_RECORD)
        for chunk in map_chunks(result):
            points, voxel = chunk.points[chunk.static], chunk.voxel[chunk.static]
            codes, rows = area_codes(points, voxel_size, bits, HALO_VOXELS)
            static.append(codes, _records(MAP_RECORD, point=points[rows], voxel=voxel[rows]))
        queries = AreaSpill(Path(folder) / "queries", QUERY_RECORD)
        counts = np.zeros(4, np.int64)  # N_s, N_d, static kept, dynamic removed
        for points, dynamic, *in_map in gt_chunks:
            dynamic = np.asarray(dynamic, bool)
            ask = ~in_map[0] if in_map else np.ones(len(points), bool)
            # the points not asked are in the map: kept (a dynamic one is not removed)
            counts += [(~dynamic).sum(), dynamic.sum(), (~dynamic & ~ask).sum(), 0]
            asked = np.asarray(points)[ask]
            codes, rows = area_codes(asked, voxel_size, bits)
            queries.append(
                codes, _records(QUERY_RECORD, point=asked[rows], dynamic=dynamic[ask][rows])
            )
        lock = threading.Lock()
        logger.info(
            "scoring %d queries in %d areas (%d static map records)",
            queries.records,
            len(queries.codes()),
            static.records,
        )

        def count(code: int) -> np.ndarray:
            spilled = static.read(code)
            buckets = StaticBuckets(index, voxel_size, spilled["point"], spilled["voxel"], lock)
            del spilled
            kept = removed = 0
            for start in range(0, queries.count(code), QUERY_BATCH):  # read batch by batch
                batch = queries.read(code, start, QUERY_BATCH)
                lost = ~buckets.near(batch["point"], tolerance)
                dynamic = batch["dynamic"].astype(bool)
                kept += int((~dynamic & ~lost).sum())
                removed += int((dynamic & lost).sum())
            return np.array([0, 0, kept, removed], np.int64)

        counts = sum(_in_threads(count, queries.codes()), counts)
    return GhostScores(*(int(c) for c in counts))


def _records(dtype: np.dtype, **columns: np.ndarray) -> np.ndarray:
    records = np.empty(len(next(iter(columns.values()))), dtype)
    for name, column in columns.items():
        records[name] = column
    return records


def _in_threads(function: Callable, items: Iterable, threads: int | None = None) -> Iterator:
    """``function`` of every item on ``threads`` threads (numpy's loops release the GIL), at
    most twice as many items in flight as threads: memory stays a few chunks'."""
    threads = threads or SCORING_THREADS
    with ThreadPoolExecutor(threads) as pool:
        pending: deque = deque()
        for item in items:
            pending.append(pool.submit(function, item))
            if len(pending) >= 2 * threads:
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
