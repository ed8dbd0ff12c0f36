"""Per-id state in fixed-size pages, the idle ones on disk: memory follows the ids in use.

Voxel (and guard cell) ids are given in creation order, so a drive through new streets touches
the pages of the recent ids only (and the old ones where it comes back). ``PagedArray`` is a
1-D array over ids whose pages of ``PAGE`` ids live in one resident buffer (a page table maps a
page to its slot: a gather is two vectorised lookups, no sort); a page left untouched for
``idle_ticks`` ticks (scans, ``advance``) or beyond ``resident_pages`` is written to its
folder (atomically, only when changed since it was read) and dropped, and read back when an id
of it is touched again. Pages never written are zero.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from staticmap.atomic import atomic_path

logger = logging.getLogger(__name__)

PAGE_BITS = 16  # 65,536 ids a page: 64 KB (flags) to 512 KB (keys), ~8 KITTI-360 scans' new voxels
IDLE_TICKS = 100  # scans a page stays without use: 100 m of road at 10 m/s, the sensor's reach
# At most this many pages resident (4.2 M ids: 32 MB of keys, 4 MB of a flag), the least
# recently used out: the bound of the free-space pass and the decision, which read the pages
# scan after scan; a bounded area of more voxels than that (the fixed-area soak has 2.6 M)
# reads pages back as it goes.
RESIDENT_PAGES = 64


class PagedArray:
    def __init__(self, dtype, folder: Path | str, name: str, idle_ticks: int | None = None,
                 resident_pages: int | None = None, page_bits: int | None = None):
        # the module's settings where not given (read now: tests shrink them)
        self.dtype, self.folder, self.name = np.dtype(dtype), Path(folder), name
        self.idle_ticks = IDLE_TICKS if idle_ticks is None else idle_ticks
        self.resident_pages = max(1, RESIDENT_PAGES if resident_pages is None else resident_pages)
        self.bits = PAGE_BITS if page_bits is None else page_bits
        self.page = 1 << self.bits
        self.size = 0
        self._slot = np.zeros(0, np.int64)  # per page: its slot in the buffer, -1 when out
        self._tick_used = np.zeros(0, np.int64)  # per page: the tick of its last use
        self._order_used = np.zeros(0, np.int64)  # per page: the operation of its last use
        self._on_disk = np.zeros(0, bool)
        self._dirty = np.zeros(0, bool)
        self._buffer = np.zeros((0, self.page), self.dtype)
        self._free: list[int] = []
        self.tick = self._operation = 0
        self.spilled = self.loaded = 0  # pages written out / read back (the soak's counts)
        self.read_only = False  # another process's copy (``__setstate__``): never writes

    def __len__(self) -> int:
        return self.size

    def __getstate__(self) -> dict:
        """Pickled without its resident pages: ``flush`` first, the copy reads them from disk."""
        if self._dirty.any():
            raise RuntimeError(f"{self.name}: pages changed since the last flush")
        state = dict(self.__dict__)
        state["_slot"] = np.full(len(self._slot), -1, np.int64)
        state["_buffer"], state["_free"] = np.zeros((0, self.page), self.dtype), []
        state["read_only"] = True
        return state

    def resize(self, size: int) -> None:
        """At least ``size`` ids (the new ones zero)."""
        if size <= self.size:
            return
        self.size = size
        pages = (size + self.page - 1) >> self.bits
        if pages > len(self._slot):
            grow = pages - len(self._slot)
            self._slot = np.r_[self._slot, np.full(grow, -1, np.int64)]
            for name in ("_tick_used", "_order_used"):
                setattr(self, name, np.r_[getattr(self, name), np.zeros(grow, np.int64)])
            self._on_disk, self._dirty = (np.r_[a, np.zeros(grow, bool)]
                                          for a in (self._on_disk, self._dirty))

    def _file(self, page: int) -> Path:
        return self.folder / f"{self.name}_{page:06d}.npy"

    def _flat(self, ids: np.ndarray, write: bool) -> np.ndarray:
        """Positions of ``ids`` in the flat buffer, their pages made resident first."""
        ids = np.asarray(ids, np.int64)
        if len(ids) and (int(ids.min()) < 0 or int(ids.max()) >= self.size):
            raise IndexError(f"{self.name}: ids outside 0 to {self.size - 1}")
        pages = ids >> self.bits
        self._operation += 1
        self._tick_used[pages] = self.tick
        self._order_used[pages] = self._operation  # first: ``_bring`` keeps these resident
        slots = self._slot[pages]
        if len(slots) and int(slots.min()) < 0:
            self._bring(np.unique(pages[slots < 0]))
            slots = self._slot[pages]
        if write:
            if self.read_only:
                raise RuntimeError(f"{self.name}: a read-only copy")
            self._dirty[pages] = True
        return slots * self.page + (ids & (self.page - 1))

    def _bring(self, pages: np.ndarray) -> None:
        """Make ``pages`` resident: room made by the least recently used others."""
        resident = np.flatnonzero(self._slot >= 0)
        over = len(resident) + len(pages) - self.resident_pages
        if over > 0:
            # the pages of the running operation stay
            candidates = resident[self._order_used[resident] < self._operation]
            self._drop(candidates[np.argsort(self._order_used[candidates])[:over]])
        for page in pages.tolist():
            if not self._free:
                rows = max(8, len(self._buffer) // 2)
                self._free = list(range(len(self._buffer) + rows - 1, len(self._buffer) - 1, -1))
                # zeros (calloc): the spare rows take no memory until a page is brought there
                grown = np.zeros((len(self._buffer) + rows, self.page), self.dtype)
                grown[:len(self._buffer)] = self._buffer
                self._buffer = grown
            slot = self._free.pop()
            if self._on_disk[page]:
                self._buffer[slot] = np.load(self._file(page))
                self.loaded += 1
            else:
                self._buffer[slot] = 0
            self._slot[page] = slot

    def _drop(self, pages: np.ndarray) -> None:
        """Write the changed ones of ``pages`` to disk and give their slots back."""
        for page in pages.tolist():
            if self._dirty[page]:
                self._write(page)
                self.spilled += 1
            self._free.append(int(self._slot[page]))
            self._slot[page] = -1

    def _write(self, page: int) -> None:
        """A resident page to its file, atomically; it is then clean."""
        self.folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(self._file(page)) as tmp:
            np.save(tmp, self._buffer[int(self._slot[page])])
        self._on_disk[page], self._dirty[page] = True, False

    def advance(self) -> None:
        """One tick (a scan): pages idle for ``idle_ticks`` ticks go to disk."""
        self.tick += 1
        resident = np.flatnonzero(self._slot >= 0)
        self._drop(resident[self._tick_used[resident] < self.tick - self.idle_ticks])

    def flush(self) -> None:
        """Write every changed page (another process reads them: ``__getstate__``)."""
        for page in np.flatnonzero((self._slot >= 0) & self._dirty).tolist():
            self._write(page)

    @property
    def resident(self) -> int:
        """Pages in memory now."""
        return int((self._slot >= 0).sum())

    # ``_flat`` first, the buffer after: bringing pages in may replace the buffer
    def gather(self, ids: np.ndarray) -> np.ndarray:
        flat = self._flat(ids, write=False)
        return self._buffer.reshape(-1)[flat]

    def scatter(self, ids: np.ndarray, values) -> None:
        flat = self._flat(ids, write=True)
        self._buffer.reshape(-1)[flat] = values

    def add_at(self, ids: np.ndarray, values) -> None:
        """``np.add.at`` (repeated ids add up)."""
        flat = self._flat(ids, write=True)
        np.add.at(self._buffer.reshape(-1), flat, values)

    def or_at(self, ids: np.ndarray, values) -> None:
        """``np.bitwise_or.at`` (repeated ids combine)."""
        flat = self._flat(ids, write=True)
        np.bitwise_or.at(self._buffer.reshape(-1), flat, values)

    def to_array(self) -> np.ndarray:
        """The whole array in memory (tests, small maps, the pseudo-labels), page by page."""
        whole = np.zeros(self.size, self.dtype)
        for start in range(0, self.size, self.page):
            ids = np.arange(start, min(start + self.page, self.size))
            whole[ids] = self.gather(ids)
        return whole

    def sum(self) -> int:
        """The sum over every id, page by page (the counts of a flag)."""
        return sum(int(self.gather(np.arange(start, min(start + self.page, self.size))).sum())
                   for start in range(0, self.size, self.page))
