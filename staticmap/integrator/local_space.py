"""Free space as the scans come (the online mapper's): each scan cast once, into the tracked
voxels near the sensor only.

The batch pass (``VoxelMapIntegrator.integrate_free_space``) casts every scan into the tracked
voxels of the finished map. Online the map is not finished, so a ``LocalFreeSpace`` holds a
``FreeSpace`` of the occupied voxels within ``free_space_range + margin`` of the sensor (the
only ones its rays reach), built again every ``refresh`` scans or when the sensor has moved
``margin`` metres (with ``background``, in a thread while the scans go on into the old one): the voxels that appeared since are tracked from then on (their tallies
start then), the tallies of voxels still in the window are carried over by key, and the void
flags of the voxels that leave it are final (their tallies leave memory). Void flags go into
the integrator's ``void`` pages, so the map's decision (``streamed``) reads them as it reads
the batch pass's. What differs from the batch pass: a scan's rays count only for voxels that
were occupied at the last rebuild before it (the batch pass counts every scan against the
final map), and a scan never revises voxels that left the window before it came.
"""

from __future__ import annotations

import logging
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np

from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.keys import X_SHIFT, unpack_axes
from staticmap.integrator.store import read_rays
from staticmap.integrator.tolerance import end_tolerance

logger = logging.getLogger(__name__)


class LocalFreeSpace:
    """The free-space tallies of the voxels near the sensor, cast scan by scan."""

    def __init__(
        self,
        integrator,
        refresh: int = 10,
        margin: float = 20.0,
        background: bool = False,
        ray_stride: int | None = None,
    ):
        """``ray_stride``: every how many points a ray is cast (None: ``integrator.ray_stride``)."""
        self.integrator, self.config = integrator, integrator.config
        if ray_stride is not None:
            self.config = self.config.model_copy(update={"ray_stride": ray_stride})
        self.refresh, self.margin = refresh, margin
        self.space: FreeSpace | None = None
        self.ids = np.zeros(0, np.int64)  # voxel id of each of the space's occupied keys
        self.centre = np.zeros(3)
        self.since = 0  # scans cast since the last rebuild
        self.rebuilds = 0
        # The next window's FreeSpace, built in a thread while the scans go on into this one
        # (the keys are taken here, in the caller's thread: the index is not shared).
        self._executor = ThreadPoolExecutor(1, thread_name_prefix="window") if background else None
        self._next: tuple[Future, np.ndarray, np.ndarray] | None = None
        integrator.flags.new("void", len(integrator.index))

    @property
    def tracked(self) -> int:
        """Voxels whose tallies are in memory now."""
        return 0 if self.space is None else len(self.space.tracked)

    def add_scan(self, index: int) -> None:
        """Cast the stored scan ``index`` once (rebuilding the window first when it is due)."""
        origin = np.asarray(self.integrator.store.origins[index], np.float64)
        moved = float(np.linalg.norm((origin - self.centre)[:2]))
        if self._next is not None and self._next[0].done():
            self._swap(*self._next)
        elif self.space is None:
            self._swap(*self._start(origin, wait=True))
        elif self._next is None and (self.since >= self.refresh or moved > self.margin):
            self._next = self._start(origin, wait=self._executor is None)
            if self._executor is None:
                self._swap(*self._next)
        points, voxel, ground = read_rays(self.integrator.store.scan_file(index))
        seen = self.space.add_scan(
            origin,
            points,
            self.integrator.voxel_keys.gather(voxel),
            False,
            end_tolerance(points, origin, ground, self.config),
        )
        self.integrator.guard.add_free(points, seen, self.config.voxel_size)
        self.since += 1

    def decide(self) -> None:
        """The void flags of the window's voxels from their tallies so far (before a map)."""
        void = self.integrator.flags.pages["void"]
        void.resize(len(self.integrator.index))
        if self.space is not None and len(self.ids):
            void.scatter(self.ids, self.space.void())
        self.integrator.flags.drop("guarded")  # decided again with the new void flags

    def _start(self, origin: np.ndarray, wait: bool) -> tuple[Future, np.ndarray, np.ndarray]:
        """The next window for ``origin``, built now (``wait``) or in the thread: a future of
        ``_Window`` (the new FreeSpace and how the old window's tallies and voxels map onto
        it), the voxels' ids, ``origin``."""
        keys, ids = self._window(origin)
        ground = self.integrator.flags.ground
        ground.resize(len(self.integrator.index))
        ground_keys = keys[ground.gather(ids) > 0] if len(ids) else None
        old = None if self.space is None else (self.space.tracked, self.ids)
        arguments = (keys, self.config, ground_keys, old, ids)
        if wait or self._executor is None:
            future: Future = Future()
            future.set_result(_next_window(*arguments))
        else:
            future = self._executor.submit(_next_window, *arguments)
        return future, ids, origin.copy()

    def _swap(self, future: Future, ids: np.ndarray, origin: np.ndarray) -> None:
        """The new window in place: the final decisions of the voxels that leave it written
        first, the tallies carried over where the windows overlap (the voxels that stay are
        decided before the next map, ``decide``)."""
        window = future.result()
        old, space = self.space, window.space
        if old is not None:
            void = self.integrator.flags.pages["void"]
            void.resize(len(self.integrator.index))
            if len(window.leaving):
                void.scatter(self.ids[window.leaving], old.void(rows=window.leaving))
            self.integrator.flags.drop("guarded")
            space.free_scans[window.rows] = old.free_scans[window.old_rows]
        self.space, self.ids, self.centre, self.since = space, ids, origin, 0
        self._next = None
        self.rebuilds += 1
        logger.debug("free space window: %d occupied, %d tracked", len(ids), len(space.tracked))

    def close(self) -> None:
        """The thread ended (a window still being built is dropped)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None
        self._next = None

    def _window(self, origin: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(keys, ids) of the occupied voxels in the areas within reach of ``origin``."""
        index, size = self.integrator.index, self.config.voxel_size
        reach = self.config.free_space_range + self.margin
        side = (1 << index.bits) * size  # an area's square, metres
        offset = 1 << (X_SHIFT // 2 - 1)  # the packed coordinates' offset
        parts = []
        for code in index.codes():
            corner = (np.array([code >> 32, code & 0xFFFFFFFF]) << index.bits) - offset
            low = corner * size
            nearest = np.clip(origin[:2], low, low + side)
            if np.linalg.norm(nearest - origin[:2]) <= reach:
                parts.append(index.area_keys(code))
        if not parts:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        keys = np.concatenate([k for k, _ in parts])
        ids = np.concatenate([i for _, i in parts]).astype(np.int64)
        # The areas' corners reach beyond the circle (a 51 m area, up to 3x its area): the
        # voxels themselves, by their centres.
        i, j, _ = unpack_axes(keys)
        dx, dy = (i + 0.5) * size - origin[0], (j + 0.5) * size - origin[1]
        near = dx * dx + dy * dy <= reach * reach
        return keys[near], ids[near]


@dataclass
class _Window:
    """A new window's FreeSpace; the rows of its tracked voxels (``rows``) that the old
    window tracked (at ``old_rows``), and the rows of the old window's occupied voxels that
    it does not hold (``leaving``: their decisions are final)."""

    space: FreeSpace
    rows: np.ndarray
    old_rows: np.ndarray
    leaving: np.ndarray


def _next_window(keys, config, ground_keys, old, ids) -> _Window:
    """``_Window`` of the occupied ``keys`` (voxel ``ids``); ``old``: the old window's
    (tracked keys, occupied ids), or None. Sorted-array work that releases the GIL: in the
    thread, not in the ``add`` that swaps the windows in."""
    space = FreeSpace(keys, config, ground_keys=ground_keys)
    empty = np.zeros(0, np.int64)
    if old is None:
        return _Window(space, empty, empty, empty)
    old_tracked, old_ids = old
    rows, old_rows = empty, empty
    if len(old_tracked) and len(space.tracked):
        at = np.minimum(np.searchsorted(old_tracked, space.tracked), len(old_tracked) - 1)
        both = old_tracked[at] == space.tracked
        rows, old_rows = np.flatnonzero(both), at[both]
    leaving = np.flatnonzero(~np.isin(old_ids, ids))
    return _Window(space, rows, old_rows, leaving)
