"""Which units of a spilled structure are in memory, changed, or on disk, and which go out.

``PagedArray`` (pages of per-id state) and ``AreaIndex`` (areas of the voxel index) keep their
units differently (slots of one buffer, a dict of indexes) but decide the same way: a unit left
untouched for ``idle_ticks`` ticks (scans, ``advance``) is written out (when it changed since
it was read) and dropped; beyond ``limit`` resident units the least recently used go out first,
never one the running operation uses; a copy pickled for another process reads the units from
their files and never writes. ``Residency`` is that policy; a subclass says how a unit is
listed, written and dropped.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path


class Residency:
    """The spill policy over integer units; subclasses call ``_init_residency`` first."""

    def _init_residency(self, folder: Path | str, name: str, idle_ticks: int, limit: int) -> None:
        self.folder, self.name = Path(folder), name
        self.idle_ticks, self.limit = idle_ticks, max(1, limit)
        self._tick_used: dict[int, int] = {}
        self._order_used: dict[int, int] = {}  # the operation of each unit's last use
        self._on_disk: set[int] = set()
        self._dirty: set[int] = set()
        self.tick = self._operation = 0
        self.spilled = self.loaded = 0  # units written out / read back (the soaks' counts)
        self.read_only = False  # another process's copy (``__getstate__``): never writes

    # What a subclass provides.
    def _resident_units(self) -> list[int]:
        raise NotImplementedError

    def _save(self, unit: int) -> None:
        """Write a resident unit to its file, atomically."""
        raise NotImplementedError

    def _evict(self, unit: int) -> None:
        """Forget a resident unit's data (it is on disk, or never changed)."""
        raise NotImplementedError

    def _without_units(self, state: dict) -> None:
        """Empty a pickled state's resident units in place."""
        raise NotImplementedError

    # The policy.
    def _begin(self, units: Iterable[int]) -> None:
        """A new operation uses ``units``: they are the most recent and are kept through it."""
        self._operation += 1
        self._touch(units)

    def _touch(self, units: Iterable[int]) -> None:
        for unit in units:
            self._tick_used[unit], self._order_used[unit] = self.tick, self._operation

    def _changed(self, units: Iterable[int]) -> None:
        if self.read_only:
            raise RuntimeError(f"{self.name}: a read-only copy")
        self._dirty.update(units)

    def _make_room(self, coming: int) -> None:
        """Drop the least recently used units so that ``coming`` more fit in the limit."""
        resident = self._resident_units()
        over = len(resident) + coming - self.limit
        if over > 0:
            others = [u for u in resident if self._order_used[u] < self._operation]
            self._drop(sorted(others, key=self._order_used.__getitem__)[:over])

    def _drop(self, units: Iterable[int]) -> None:
        for unit in list(units):
            if unit in self._dirty:
                self._write(unit)
            self._evict(unit)

    def _write(self, unit: int) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        self._save(unit)
        self._on_disk.add(unit)
        self._dirty.discard(unit)
        self.spilled += 1

    def advance(self) -> None:
        """One tick (a scan): the units idle for ``idle_ticks`` ticks go to disk."""
        self.tick += 1
        oldest = self.tick - self.idle_ticks
        self._drop([u for u in self._resident_units() if self._tick_used[u] < oldest])

    def flush(self) -> None:
        """Write every changed unit (another process reads them: ``__getstate__``)."""
        for unit in sorted(self._dirty):
            self._write(unit)

    def release(self) -> None:
        """Every unit to disk and out of memory (something else needs the room)."""
        self._drop(self._resident_units())

    @property
    def resident(self) -> int:
        """Units in memory now."""
        return len(self._resident_units())

    def __getstate__(self) -> dict:
        """Pickled without its resident units: ``flush`` first, the copy reads them from disk."""
        if self._dirty:
            raise RuntimeError(f"{self.name}: units changed since the last flush")
        state = dict(self.__dict__)
        state["read_only"] = True
        self._without_units(state)
        return state
