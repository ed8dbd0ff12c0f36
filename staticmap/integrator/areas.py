"""The voxel index sharded by xy area, the areas the drive has left on disk.

One ``VoxelIndex`` (sorted keys -> the map's int32 voxel ids) per square area of
``2**area_bits`` voxels in x and y (51.2 m with 0.1 m voxels: a 64-beam scan touches about 9 to
16 of them). The ids are the whole map's, given in the order a single ``VoxelIndex`` gives them
(the new keys of a call in ascending key order), so the ids, and everything keyed by them, are
those of one index. An area untouched for ``idle_ticks`` ticks (scans, ``advance``) or beyond
``resident_areas`` is pickled to the folder (atomically, when changed since it was read) and
dropped; a lookup that reaches it reads it back (the policy is ``Residency``'s). A scan's keys are grouped by area with one
stable argsort; each area is then searched as one index is.
"""

from __future__ import annotations

import pickle
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from mambamos.files.atomic import atomic_open
from staticmap.integrator.keys import X_SHIFT
from staticmap.integrator.residency import Residency
from staticmap.integrator.unique import unique_inverse
from staticmap.integrator.voxels import MAX_VOXELS, VoxelIndex

AREA_BITS = 9  # 512 voxels: 51.2 m at 0.1 m, 154 m for the guard's 0.3 m cells
IDLE_TICKS = 100  # scans an area stays without use: 100 m of road at 10 m/s, the sensor's reach
# At most this many areas resident, least recently used out (a street's area holds ~0.1 to
# 0.5 M voxels, 1.2 to 6 MB; a scan touches 9 to 16)
RESIDENT_AREAS = 32
_FIELD = (1 << X_SHIFT // 2) - 1  # one packed coordinate (21 bits)


class AreaIndex(Residency):
    def __init__(
        self,
        folder: Path | str,
        name: str,
        area_bits: int | None = None,
        idle_ticks: int | None = None,
        resident_areas: int | None = None,
    ):
        # the module's settings where not given (read now: tests shrink them)
        self._init_residency(
            folder,
            name,
            IDLE_TICKS if idle_ticks is None else idle_ticks,
            RESIDENT_AREAS if resident_areas is None else resident_areas,
        )
        self.bits = AREA_BITS if area_bits is None else area_bits
        self._areas: dict[int, VoxelIndex] = {}  # resident, by area code
        self._count = 0

    def __len__(self) -> int:
        return self._count

    def area_codes(self, keys: np.ndarray) -> np.ndarray:
        """The area of each key: its x and y fields over ``2**area_bits``, packed."""
        keys = np.asarray(keys, np.int64)
        x = keys >> (X_SHIFT + self.bits)
        y = ((keys >> (X_SHIFT // 2)) & _FIELD) >> self.bits
        return (x << 32) | y

    def _by_area(self, keys: np.ndarray) -> Iterator[tuple[int, np.ndarray]]:
        """(area code, positions of its keys in ``keys``, in their order)."""
        codes = self.area_codes(keys)
        if not len(codes):
            return
        # A scan's areas lie in a small box: numbered within it, they sort as int16, which
        # numpy's stable sort does by radix (a third of the int64 sort's time)
        x, y = codes >> 32, codes & 0xFFFFFFFF
        x0, y0 = int(x.min()), int(y.min())
        width = int(y.max()) - y0 + 1
        if (int(x.max()) - x0 + 1) * width < 2**15:
            order = np.argsort(((x - x0) * width + (y - y0)).astype(np.int16), kind="stable")
        else:
            order = np.argsort(codes, kind="stable")
        codes = codes[order]
        starts = np.r_[0, np.flatnonzero(codes[1:] != codes[:-1]) + 1, len(codes)]
        for start, stop in zip(starts[:-1].tolist(), starts[1:].tolist()):
            if start < stop:
                yield int(codes[start]), order[start:stop]

    def _file(self, code: int) -> Path:
        return self.folder / f"{self.name}_{code:016x}.pkl"

    def _area(self, code: int, create: bool = False) -> VoxelIndex | None:
        """The area's index, read back when it is on disk; None where it has no voxel."""
        if code not in self._areas and code not in self._on_disk and not create:
            return None
        self._touch((code,))
        if code in self._areas:
            return self._areas[code]
        self._make_room(1)
        if code in self._on_disk:
            with open(self._file(code), "rb") as handle:
                self._areas[code] = pickle.load(handle)
            self.loaded += 1
        else:
            self._areas[code] = VoxelIndex()
        return self._areas[code]

    # ``Residency``'s units are the areas
    def _resident_units(self) -> list[int]:
        return list(self._areas)

    def _save(self, code: int) -> None:
        with atomic_open(self._file(code), "wb") as handle:
            pickle.dump(self._areas[code], handle, protocol=pickle.HIGHEST_PROTOCOL)

    def _evict(self, code: int) -> None:
        del self._areas[code]

    def _without_units(self, state: dict) -> None:
        state["_areas"] = {}

    def lookup(self, keys: np.ndarray) -> np.ndarray:
        """Voxel ids of ``keys``; -1 where a key has no voxel."""
        keys = np.asarray(keys, np.int64)
        self._begin(())  # the areas it reaches are kept through it
        ids = np.full(len(keys), -1, np.int64)
        for code, part in self._by_area(keys):
            area = self._area(code)
            if area is not None:
                ids[part] = area.lookup(keys[part])
        return ids

    def insert(self, keys: np.ndarray) -> np.ndarray:
        """Voxel ids of ``keys``, new voxels (ids in ascending key order) for unseen keys."""
        _, ids, inverse = self.insert_numbered(keys)
        return ids[inverse]

    def insert_numbered(self, keys: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``insert``, as (the sorted distinct keys, their ids, each key's position among
        them): the ids of ``keys`` are ``ids[inverse]``."""
        unique, inverse = unique_inverse(keys)
        return unique, self.insert_sorted(unique), inverse

    def insert_sorted(self, unique: np.ndarray) -> np.ndarray:
        """``insert`` of sorted distinct keys (``unique.distinct_keys``): the id of each."""
        self._changed(())  # a read-only copy cannot
        unique = np.asarray(unique, np.int64)
        ids = self.lookup(unique)
        new = np.flatnonzero(ids < 0)
        if self._count + len(new) > MAX_VOXELS:
            raise OverflowError(f"more than {MAX_VOXELS} voxels: the index's ids are int32")
        ids[new] = np.arange(self._count, self._count + len(new))
        self._count += len(new)
        for code, part in self._by_area(unique[new]):
            self._area(code, create=True).add(unique[new[part]], ids[new[part]])
            self._changed((code,))
        return ids

    def codes(self) -> list[int]:
        """Every area holding a voxel."""
        return sorted(self._on_disk | set(self._areas))

    def area_keys(self, code: int) -> tuple[np.ndarray, np.ndarray]:
        """(sorted keys, voxel ids) of one area."""
        self._begin(())
        return self._area(code).sorted_keys()

    def sorted_keys(self, release: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """(keys in ascending order, the voxel id of each) of the whole map (one group of
        tiles, small maps). Sorted a strip of areas at a time: x is the key's most significant
        field, so the strips of one x range follow each other in key order; ``release`` drops
        each strip's areas once copied (they must be on disk: ``flush``), so the copy takes
        the areas' place instead of adding to them."""
        if release and self._dirty:
            raise RuntimeError(f"{self.name}: areas changed since the last flush")
        keys, ids = np.empty(len(self), np.int64), np.empty(len(self), np.int32)
        codes = np.array(self.codes(), np.int64)
        starts = np.r_[0, np.flatnonzero(np.diff(codes >> 32)) + 1, len(codes)]
        filled = 0
        for start, stop in zip(starts[:-1].tolist(), starts[1:].tolist()):
            strip = [int(code) for code in codes[start:stop]]
            parts = [self.area_keys(code) for code in strip]
            strip_keys = np.concatenate([k for k, _ in parts])
            strip_ids = np.concatenate([i for _, i in parts])
            del parts
            if release:
                self._drop([code for code in strip if code in self._areas])
            order = np.argsort(strip_keys, kind="stable")
            keys[filled : filled + len(order)] = strip_keys[order]
            ids[filled : filled + len(order)] = strip_ids[order]
            filled += len(order)
        return keys, ids

    def keys_by_id(self) -> np.ndarray:
        """The key of every voxel, indexed by voxel id (small maps, benchmarks' checks)."""
        keys, ids = self.sorted_keys()
        by_id = np.empty(len(self), np.int64)
        by_id[ids] = keys
        return by_id
