"""Ground-truth scoring of a streamed map without a k-d tree over all its points.

``staticmap.metrics.score_map`` asks, for every ground-truth point, whether an output point lies
within the tolerance (0.05 m), with a k-d tree over the output map: about 45 bytes a map point
(a float64 copy, the tree's index and nodes). Here the static map's points are grouped by the
map's own voxels (12 bytes a point plus 24 a voxel, no sort): when the tolerance is at most half
a voxel, every point within it lies in the query's voxel or in the next one along each axis on
the side of the voxel the query lies in, so 8 voxels hold every candidate. The distances are
the tree's (float64, the same sums), so the scores are ``score_map``'s exactly.

In the build the ground truth is the scans' own points, and the static map is made of them: a
point the map kept static is 0 m from itself, so only the others (moving, over the voxel cap:
5 % of a simulated drive's points) are looked up (``scan_truth``).
"""

from __future__ import annotations

import itertools
import os
from collections import deque
from concurrent.futures import ThreadPoolExecutor
from typing import Callable, Iterable, Iterator

import numpy as np

from staticmap.integrator.keys import pack_axes
from staticmap.integrator.result import StreamedMap, map_chunks, static_points
from staticmap.integrator.voxels import VoxelIndex
from staticmap.metrics import TOLERANCE, GhostScores, score_map

# The scoring runs last, when the labeler process has drawn the picture and left its core.
SCORING_THREADS = min(2, len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity")
                      else os.cpu_count() or 1)


class StaticBuckets:
    """The static map's points in voxel-id order, with each voxel's range (CSR)."""

    def __init__(self, result: StreamedMap, index: VoxelIndex, voxel_size: float):
        self.index, self.voxel_size = index, voxel_size
        count = np.zeros(len(index), np.int64)
        for chunk in map_chunks(result):
            np.add.at(count, chunk.voxel[chunk.static], 1)
        self.offsets = np.zeros(len(index) + 1, np.int64)
        np.cumsum(count, out=self.offsets[1:])
        del count
        self.points = np.empty((int(self.offsets[-1]), 3), np.float32)
        fill = self.offsets[:-1].copy()  # next free row of each voxel
        for chunk in map_chunks(result):
            voxel, points = chunk.voxel[chunk.static], chunk.points[chunk.static]
            order = np.argsort(voxel, kind="stable")
            voxel = voxel[order]
            starts = np.r_[0, np.flatnonzero(np.diff(voxel)) + 1]
            rank = np.arange(len(voxel)) - np.repeat(starts, np.diff(np.r_[starts, len(voxel)]))
            self.points[fill[voxel] + rank] = points[order]
            np.add.at(fill, voxel, 1)

    def near(self, queries: np.ndarray, tolerance: float) -> np.ndarray:
        """Per query point: a static map point lies within ``tolerance`` (<= half a voxel)."""
        queries = np.asarray(queries, np.float64)
        scaled = queries / self.voxel_size
        voxel = np.floor(scaled).astype(np.int64)
        side = np.where(scaled - voxel < 0.5, -1, 1)  # the neighbour voxel the tolerance reaches
        found = np.zeros(len(queries), bool)
        for steps in itertools.product((0, 1), repeat=3):
            pending = np.flatnonzero(~found)  # most queries are found in their own voxel
            shifted = [voxel[pending, a] + steps[a] * side[pending, a] for a in range(3)]
            ids = self.index.lookup(pack_axes(*shifted))
            inside = pending[ids >= 0]
            ids = ids[ids >= 0]
            start = self.offsets[ids]
            size = self.offsets[ids + 1] - start
            query = np.repeat(inside, size)
            first = np.repeat(np.cumsum(size) - size, size)
            rows = np.repeat(start, size) + np.arange(len(query)) - first
            delta = self.points[rows].astype(np.float64) - queries[query]
            distance = np.sqrt(delta[:, 0] ** 2 + delta[:, 1] ** 2 + delta[:, 2] ** 2)
            found[query[distance <= tolerance]] = True
        return found


def scan_truth(integrator, labelled: set[int]) -> Iterator[tuple[np.ndarray, ...]]:
    """(points, moving ground truth, in the static map) of every labelled scan of a build's
    ``integrator`` (a ``VoxelMapIntegrator``): the third flag marks the points the static map
    holds themselves (kept under the cap and judged static), as ``streamed()`` decides them."""
    for index, data in integrator.scan_data():
        if index not in labelled:
            continue
        kept = data["kept"]
        in_map = np.zeros(len(data["points"]), bool)
        in_map[kept] = ~integrator.moving_points(data["log_odds"][kept], data["voxel"][kept])
        yield data["points"], data["moving_gt"], in_map


def score_streamed(result: StreamedMap, index: VoxelIndex, voxel_size: float,
                   gt_chunks: Iterable[tuple[np.ndarray, ...]],
                   tolerance: float = TOLERANCE) -> GhostScores:
    """``score_map`` of the static map of ``result`` against ground truth, chunk by chunk.

    A chunk is (points, dynamic flags) or (points, dynamic flags, in the static map): points
    flagged as themselves in the static map are within the tolerance without a look-up."""
    if tolerance > voxel_size / 2:  # candidates beyond the 8 voxels: the k-d tree
        return score_map(static_points(result), (chunk[:2] for chunk in gt_chunks), tolerance,
                         workers=-1)
    buckets = StaticBuckets(result, index, voxel_size)

    def count(chunk) -> np.ndarray:  # N_s, N_d, static kept, dynamic removed
        points, dynamic, *in_map = chunk
        dynamic = np.asarray(dynamic, bool)
        ask = ~in_map[0] if in_map else np.ones(len(points), bool)
        removed = np.zeros(len(points), bool)
        removed[ask] = ~buckets.near(np.asarray(points)[ask], tolerance)
        return np.array([(~dynamic).sum(), dynamic.sum(), (~dynamic & ~removed).sum(),
                         (dynamic & removed).sum()], np.int64)

    counts = sum(_in_threads(count, gt_chunks), np.zeros(4, np.int64))
    return GhostScores(*(int(c) for c in counts))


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
