"""Free space as the scans come (the online mapper's): each scan cast once, into the tracked
voxels near the sensor only.

The batch pass (``VoxelMapIntegrator.integrate_free_space``) casts every scan into the tracked
voxels of the finished map. Online the map is not finished, so a ``LocalFreeSpace`` holds a
``FreeSpace`` of the occupied voxels within ``free_space_range + margin`` of the sensor (the
only ones its rays reach) that are not void yet (``local_window``: a void voxel is decided for
good), built again every ``refresh`` scans or when the sensor has moved ``margin`` metres
(with ``background``, in a thread while the scans go on into the old one): the voxels that
appeared since are tracked from then on (their tallies start then), the tallies of voxels still
in the window are carried over by key, and the void flags of the voxels that leave it are final
(their tallies leave memory). Void flags go into the integrator's ``void`` pages, only ever
turned on, so the map's decision (``streamed``) reads them as it reads the batch pass's. What
differs from the batch pass: a scan's rays count only for voxels that were occupied and
undecided at the last rebuild before it (the batch pass counts every scan against the final
map), and a scan never revises voxels that left the window before it came.
"""

from __future__ import annotations

import logging
from concurrent.futures import Future, ThreadPoolExecutor

import numpy as np

from staticmap.heap import trim_heap
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.keys import voxel_keys
from staticmap.integrator.local_window import next_window, voxels_in_reach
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
        self.ids = np.zeros(0, np.int32)  # voxel id of each of the space's occupied keys
        self.centre = np.zeros(3)
        self.since = 0  # scans cast since the last rebuild
        self.rebuilds = 0
        # The next window's FreeSpace, built in a thread while the scans go on into this one
        # (the keys are taken here, in the caller's thread: the index is not shared).
        self._executor = ThreadPoolExecutor(1, thread_name_prefix="window") if background else None
        self._next: tuple[Future, np.ndarray] | None = None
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
        points, _, ground = read_rays(self.integrator.store.scan_file(index))
        # The hits' keys from the stored points (the float32 points the index keyed), not
        # from the per-id key pages: the online cast reads no page of old ids, so those go to
        # disk as the drive leaves them (8 bytes a voxel).
        seen = self.space.add_scan(
            origin,
            points,
            voxel_keys(points, self.config.voxel_size),
            False,
            end_tolerance(points, origin, ground, self.config),
        )
        self.integrator.guard.add_free(points, seen, self.config.voxel_size)
        self.since += 1

    def decide(self) -> None:
        """The void flags of the window's voxels from their tallies so far (before a map)."""
        if self.space is not None and len(self.ids):
            self._set_void(self.ids, self.space.void())
        self.integrator.flags.drop("guarded")  # decided again with the new void flags

    def _set_void(self, ids: np.ndarray, void: np.ndarray) -> None:
        """Turn on the void flag of ``ids`` where ``void``; never off: a flag set by an earlier
        window (a voxel decided, or one that left and came back) stays."""
        page = self.integrator.flags.pages["void"]
        page.resize(len(self.integrator.index))
        turned = ids[void & ~page.gather(ids)]  # written alone: the other pages stay clean
        if len(turned):
            page.scatter(turned, True)

    def _start(self, origin: np.ndarray, wait: bool) -> tuple[Future, np.ndarray]:
        """The next window for ``origin``, built now (``wait``) or in the thread: a future of
        ``Window`` (the new FreeSpace and how the old window's tallies and voxels map onto
        it), ``origin``. The keys are taken here, in the caller's thread (the index and the
        pages are not shared): the voxels in reach less those void already."""
        index = self.integrator.index
        reach = self.config.free_space_range + self.margin
        keys, ids = voxels_in_reach(index, origin, reach, self.config.voxel_size)
        flags = self.integrator.flags
        for page in (flags.ground, flags.pages["void"]):
            page.resize(len(index))
        ground_keys = keys[flags.ground.gather(ids) > 0] if len(ids) else None
        decided = None
        if len(ids):
            undecided = ~flags.pages["void"].gather(ids)
            decided = keys[~undecided]
            keys, ids = keys[undecided], ids[undecided]
        old = None if self.space is None else (self.space, self.ids)
        arguments = (keys, ids, self.config, ground_keys, old, decided)
        if wait or self._executor is None:
            future: Future = Future()
            future.set_result(next_window(*arguments))
        else:
            future = self._executor.submit(next_window, *arguments)
        return future, origin.copy()

    def _swap(self, future: Future, origin: np.ndarray) -> None:
        """The new window in place: the decisions of the old window's voxels written first
        (final for those that leave it), the tallies carried over where the windows overlap
        (the voxels that stay are decided again before the next map, ``decide``)."""
        window = future.result()
        old, space = self.space, window.space
        if old is not None:
            void = window.old_void.copy()
            if len(window.leaving):
                void[window.leaving] |= old.void(rows=window.leaving)
            self._set_void(self.ids, void)
            self.integrator.flags.drop("guarded")
        window.carry(old)
        self.space, self.ids, self.centre, self.since = space, window.ids, origin, 0
        self._next = None
        self.rebuilds += 1
        del old, window, future  # the old window and the rows, then their pages back
        trim_heap()
        logger.debug("free space window: %d occupied, %d tracked", len(self.ids), self.tracked)

    def close(self) -> None:
        """The thread ended (a window still being built is dropped)."""
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None
        self._next = None
