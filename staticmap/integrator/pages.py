"""Per-id state in fixed-size pages, the idle ones on disk: memory follows the ids in use.

Voxel (and guard cell) ids are given in creation order, so a drive through new streets touches
the pages of the recent ids only (and the old ones where it comes back). ``PagedArray`` is a
1-D array over ids whose pages of ``PAGE`` ids live in one resident buffer (a page table maps a
page to its slot: a gather is two vectorised lookups, no sort); a page left untouched for
``idle_ticks`` ticks (scans, ``advance``) or beyond ``resident_pages`` is written to its
folder (atomically, only when changed since it was read) and dropped, and read back when an id
of it is touched again (the policy is ``Residency``'s). Pages never written are zero.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.files.atomic import atomic_path
from mambamos.kernels import kernel
from staticmap.integrator.residency import Residency

PAGE_BITS = 16  # 65,536 ids a page: 64 KB (flags) to 512 KB (keys), ~8 KITTI-360 scans' new voxels
IDLE_TICKS = 100  # scans a page stays without use: 100 m of road at 10 m/s, the sensor's reach
# At most this many pages resident (4.2 M ids: 32 MB of keys, 4 MB of a flag), the least
# recently used out: the bound of the free-space pass and the decision, which read the pages
# scan after scan; a bounded area of more voxels than that (the fixed-area soak has 2.6 M)
# reads pages back as it goes.
RESIDENT_PAGES = 64


class PagedArray(Residency):
    def __init__(
        self,
        dtype,
        folder: Path | str,
        name: str,
        idle_ticks: int | None = None,
        resident_pages: int | None = None,
        page_bits: int | None = None,
    ):
        # the module's settings where not given (read now: tests shrink them)
        self._init_residency(
            folder,
            name,
            IDLE_TICKS if idle_ticks is None else idle_ticks,
            RESIDENT_PAGES if resident_pages is None else resident_pages,
        )
        self.dtype = np.dtype(dtype)
        self.bits = PAGE_BITS if page_bits is None else page_bits
        self.page = 1 << self.bits
        self.size = 0
        self._slot = np.zeros(0, np.int64)  # per page: its slot in the buffer, -1 when out
        self._buffer = np.zeros((0, self.page), self.dtype)
        self._free: list[int] = []

    def __len__(self) -> int:
        return self.size

    def resize(self, size: int) -> None:
        """At least ``size`` ids (the new ones zero)."""
        if size <= self.size:
            return
        self.size = size
        pages = (size + self.page - 1) >> self.bits
        if pages > len(self._slot):
            self._slot = np.r_[self._slot, np.full(pages - len(self._slot), -1, np.int64)]

    def _file(self, page: int) -> Path:
        return self.folder / f"{self.name}_{page:06d}.npy"

    def _flat(self, ids: np.ndarray, write: bool) -> np.ndarray:
        """Positions of ``ids`` in the flat buffer, their pages made resident first."""
        ids = np.ascontiguousarray(ids, np.int64).reshape(-1)
        # the pages used, in one compiled pass over the ids (few pages: no sort)
        used = _pages_used(ids, self.bits, len(self._slot), self.size)
        if len(used) and used[0] < 0:
            raise IndexError(f"{self.name}: ids outside 0 to {self.size - 1}")
        self._begin(used.tolist())  # first: ``_make_room`` keeps these resident
        missing = used[self._slot[used] < 0]
        if len(missing):
            self._bring(missing)
        if write:
            self._changed(used.tolist())
        return _positions(ids, self._slot, self.bits)

    def _bring(self, pages: np.ndarray) -> None:
        """Make ``pages`` resident: room made by the least recently used others."""
        self._make_room(len(pages))
        for page in pages.tolist():
            if not self._free:
                rows = max(8, len(self._buffer) // 2)
                self._free = list(range(len(self._buffer) + rows - 1, len(self._buffer) - 1, -1))
                # zeros (calloc): the spare rows take no memory until a page is brought there
                grown = np.zeros((len(self._buffer) + rows, self.page), self.dtype)
                grown[: len(self._buffer)] = self._buffer
                self._buffer = grown
            slot = self._free.pop()
            if page in self._on_disk:
                self._buffer[slot] = np.load(self._file(page))
                self.loaded += 1
            else:
                self._buffer[slot] = 0
            self._slot[page] = slot

    # ``Residency``'s units are the pages
    def _resident_units(self) -> list[int]:
        return np.flatnonzero(self._slot >= 0).tolist()

    def _save(self, page: int) -> None:
        with atomic_path(self._file(page)) as tmp:
            np.save(tmp, self._buffer[int(self._slot[page])])

    def _evict(self, page: int) -> None:
        self._free.append(int(self._slot[page]))
        self._slot[page] = -1

    def _without_units(self, state: dict) -> None:
        state["_slot"] = np.full(len(self._slot), -1, np.int64)
        state["_buffer"], state["_free"] = np.zeros((0, self.page), self.dtype), []

    # ``_flat`` first, the buffer after: bringing pages in may replace the buffer
    def positions(self, ids: np.ndarray, write: bool = False) -> np.ndarray:
        """Positions of ``ids`` in ``flat()`` (their pages resident; with ``write``, marked
        changed), for a compiled loop that reads or updates them in place. Valid until the
        next call that may bring pages in (any other of this array's calls)."""
        return self._flat(ids, write)

    def flat(self) -> np.ndarray:
        """The resident buffer, flat (a view: what ``positions`` index)."""
        return self._buffer.reshape(-1)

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
        return sum(
            int(self.gather(np.arange(start, min(start + self.page, self.size))).sum())
            for start in range(0, self.size, self.page)
        )


@kernel
def _pages_used(ids, bits, pages, size):
    """The pages (ascending) that ``ids`` fall in; [-1] when an id lies outside 0 to size - 1."""
    mark = np.zeros(pages, np.bool_)
    for i in range(ids.shape[0]):
        if ids[i] < 0 or ids[i] >= size:
            return np.full(1, -1, np.int64)
        mark[ids[i] >> bits] = True
    return np.flatnonzero(mark)


@kernel
def _positions(ids, slot, bits):
    """Each id's position in the flat buffer: its page's slot, then its place in the page."""
    out = np.empty(ids.shape[0], np.int64)
    low = (1 << bits) - 1
    for i in range(ids.shape[0]):
        out[i] = (slot[ids[i] >> bits] << bits) + (ids[i] & low)
    return out
