"""The free-space pass over the saved scans, shared by two processes when there are two.

Every scan adds to three tallies: the tracked voxels it saw free (``FreeSpace``), the same for
held-out scans, and the guard's cells it saw into without a hit. All three are sums over
scans, so the scans can be cast in any order and by any process: the build and the labeler
process (once it has labelled every scan) claim small chunks of scans from one shared
counter until none is left, and the tallies are added up. The result is the one-process
result, exactly. The chunks go group by group (``tiles.FreeSpacePlan``): each process holds
the tracked voxels of one group of tiles at a time, its keys read from the areas of the index
that hold its tiles. The setup another process reads (``save_setup``) is small: the index, the
guard and the keys by id without their resident areas and pages (it reads them from the work
folder as its groups and scans need them), the origins and the plan.
"""

from __future__ import annotations

import os
import pickle
from pathlib import Path
from typing import Protocol

import numpy as np

from staticmap.integrator.areas import AreaIndex
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.guard import PersistenceGuard
from staticmap.integrator.pages import PagedArray
from staticmap.integrator.store import read_rays
from staticmap.integrator.tiles import FreeSpacePlan
from staticmap.integrator.tolerance import end_tolerance

CHUNK_SCANS = 2  # scans per claim: small, so the two processes end close together


class LocalClaims:
    """Chunk numbers for one process: 0, 1, 2, ..."""

    def __init__(self) -> None:
        self._next = 0

    def claim(self, total: int) -> int | None:
        if self._next >= total:
            return None
        self._next += 1
        return self._next - 1


class SharedClaims(LocalClaims):
    """Chunk numbers from a counter in shared memory (``multiprocessing.Value('i')``)."""

    def __init__(self, counter) -> None:
        self._counter = counter

    def claim(self, total: int) -> int | None:
        with self._counter.get_lock():
            chunk = self._counter.value
            if chunk >= total:
                return None
            self._counter.value = chunk + 1
        return chunk

    def exhausted(self, total: int) -> bool:
        return self._counter.value >= total


class FreeSpaceHelper(Protocol):
    """Another process that casts a share of the free-space chunks (the build's worker,
    ``staticmap.pipeline.worker``): told the setup and the scans first, asked for its tallies
    after this process has cast the chunks it claimed."""

    def cast(
        self, setup: Path, files: list[Path], held_out: list[bool], chunks: int
    ) -> SharedClaims:
        """Start casting; the claims this process shares with the helper."""

    def scans_cast(self) -> int:
        """Scans the helper has cast so far (for the progress bar)."""

    def cast_result(self, on_wait=None) -> dict[str, np.ndarray] | None:
        """The helper's tallies (None: it cast no chunk); ``on_wait()`` is called now and
        then while it still casts."""


class HelperBar:
    """A progress bar of both processes' scans: this process's ``update`` calls, and the
    helper's count (``scans_cast``), read at each update and by ``poll``."""

    def __init__(self, bar, helper: FreeSpaceHelper):
        self.bar, self.helper, self.shown = bar, helper, 0

    def update(self, count: int = 1) -> None:
        self.bar.update(count)
        self.poll()

    def poll(self) -> None:
        done = self.helper.scans_cast()
        if done > self.shown:
            self.bar.update(done - self.shown)
            self.shown = done

    def set_postfix_str(self, text: str, refresh: bool = True) -> None:
        """The bar's postfix, unless every scan is already counted."""
        if self.bar.n < self.bar.total:
            self.bar.set_postfix_str(text, refresh=refresh)

    def done(self) -> None:
        """Every scan counted: the helper's last ones, and no postfix left."""
        self.poll()
        self.bar.set_postfix_str("", refresh=True)


class FreeSpaceCaster:
    """Casts the rays of saved scans (``ScanStore`` files, ``origins`` in the same order) into
    the tallies of one process, one group of tiles (``FreeSpacePlan``) at a time: a group's
    tallies go to a file of the plan's folder when the caster moves on to the next group,
    and ``finish`` (in the build's process) adds every process's files up."""

    def __init__(
        self,
        config: IntegratorConfig,
        index: AreaIndex,
        guard: PersistenceGuard,
        origins: np.ndarray,
        plan: FreeSpacePlan,
        voxel_keys: PagedArray,
        ground: PagedArray | None = None,
        near_guard: PersistenceGuard | None = None,
    ):
        self.config, self.index, self.guard, self.plan = config, index, guard, plan
        self.near_guard = near_guard  # the near guard's cells count scans seeing into them too
        self.voxel_keys = voxel_keys  # per voxel id: its key, in pages (a scan's few resident)
        self.ground = ground  # per voxel id: holds a ground point (None: no ground known)
        self.origins = np.asarray(origins, np.float64).reshape(-1, 3)
        for counted in self._guards().values():
            counted.clear_free()
        self.group: int | None = None  # the group whose FreeSpace this caster holds
        self.space: FreeSpace | None = None
        self._members: tuple[np.ndarray, np.ndarray] | None = None  # (sorted keys, ids)
        self._tag = f"{os.getpid()}-{id(self):x}"  # tells this caster's files apart

    @staticmethod
    def save_setup(
        path: Path,
        config: IntegratorConfig,
        index: AreaIndex,
        guard: PersistenceGuard,
        origins: np.ndarray,
        plan: FreeSpacePlan,
        voxel_keys: PagedArray,
        ground: PagedArray | None = None,
        near_guard: PersistenceGuard | None = None,
    ) -> Path:
        """What another process needs to build the same caster (``from_setup``); the keys'
        pages are read from their folder (``voxel_keys.flush()`` first)."""
        plan.shared = True  # both processes' casters leave each group's table to the other
        with open(path, "wb") as handle:
            pickle.dump(
                (config, index, guard, origins, plan, voxel_keys, ground, near_guard),
                handle,
                protocol=pickle.HIGHEST_PROTOCOL,
            )
        return path

    @classmethod
    def from_setup(cls, path: Path) -> FreeSpaceCaster:
        with open(path, "rb") as handle:
            return cls(*pickle.load(handle))

    def _guards(self) -> dict[str, PersistenceGuard]:
        """The guards whose cells count the scans that saw into them, by tally name."""
        guards = {"guard": self.guard, "near_guard": self.near_guard}
        return {name: guard for name, guard in guards.items() if guard is not None}

    def _enter(self, group: int) -> None:
        """Hold the FreeSpace of ``group`` (the former group's tallies saved first)."""
        if group == self.group:
            return
        self._spill()
        self._members = self.plan.members(self.index, group)
        self.index.release()  # the group's keys are out: the areas' memory goes to the group
        self.space, self.group = self._free_space(group, *self._members), group

    def _free_space(self, group: int, keys: np.ndarray, ids: np.ndarray) -> FreeSpace:
        """The group's FreeSpace; with two processes casting, its table goes to the plan's
        folder once, and the process that comes second reads it instead of building it (the
        labeler process, joining after its labels: 0.5 CPU s of set-up at 2.9 M tracked
        voxels, a build's first group)."""
        path = self._file(group, "table", "pkl")
        if self.plan.shared and path.exists():  # written whole (atomic_open) or not at all
            return FreeSpace.with_table(path, keys, self.config)
        space = FreeSpace(keys, self.config, ground_keys=self._ground_keys(keys, ids))
        if self.plan.shared:
            space.save_table(path)
        return space

    def _ground_keys(self, keys: np.ndarray, ids: np.ndarray) -> np.ndarray | None:
        """The keys (of a group's ``keys``, voxel ``ids``) of the voxels that hold ground."""
        if self.ground is None or not len(ids):
            return None
        return keys[self.ground.gather(ids) > 0]

    def _spill(self) -> None:
        if self.space is not None:
            np.savez(
                self._file(self.group, self._tag),
                free=self.space.free_scans,
                held_out=self.space.held_out_scans,
            )
        self.space = self.group = self._members = None

    def _file(self, group: int, tag: str, suffix: str = "npz") -> Path:
        """A file of the group's in the plan's folder: a caster's tallies (``tag``: the
        caster's), or the group's table (``tag`` "table")."""
        return self.plan.folder / f"free_space_group{group:05d}_{tag}.{suffix}"

    def cast(
        self, files: list[Path], held_out: list[bool], claims: LocalClaims, progress=None
    ) -> int:
        """Cast the scans of every chunk this process claims; returns the scans cast."""
        cast = 0
        while (chunk := claims.claim(len(self.plan.chunks))) is not None:
            group, positions = self.plan.chunk(chunk)
            self._enter(group)
            for position in positions.tolist():
                points, voxel, ground = read_rays(files[position])  # memory-mapped
                origin = self.origins[position]
                # The group's occupied voxels seen free: something was there, is not (this
                # group's only: each guard cell is counted in one group).
                seen = self.space.add_scan(
                    origin,
                    points,
                    self.voxel_keys.gather(voxel),
                    held_out[position],
                    end_tolerance(points, origin, ground, self.config),
                )
                if not held_out[position]:
                    for counted in self._guards().values():
                        counted.add_free(points, seen, self.config.voxel_size)
                cast += 1
                if progress is not None:
                    progress.update(1)
        return cast

    def tallies(self) -> dict[str, np.ndarray]:
        """This process's guard tallies (its groups' tallies are in the plan's folder)."""
        self._spill()
        return {name: counted.free_scans for name, counted in self._guards().items()}

    def add(self, tallies: dict[str, np.ndarray]) -> None:
        """Add another process's tallies (same setup) to this one's."""
        for name, counted in self._guards().items():
            counted.free_scans += tallies[name]

    def finish(self, void: PagedArray, held_out_void: PagedArray | None) -> None:
        """Per voxel id, into pages: void, and void by the held-out scans (when they are
        asked), from every process's tallies of every group."""
        held = [] if self.group is None else [self.group]  # first: then its memory goes back
        for group in held + [g for g in range(self.plan.count) if g not in held]:
            if group == self.group:
                space, ids = self.space, self._members[1]
                self.space = self.group = self._members = None
            else:
                keys, ids = self.plan.members(self.index, group)
                table = self._file(group, "table", "pkl")  # its tracked keys, when written
                space = FreeSpace(
                    keys,
                    self.config,
                    cast=False,
                    tracked=(FreeSpace.saved_tracked(table) if table.exists() else None),
                    ground_keys=self._ground_keys(keys, ids),
                )
            for path in sorted(self.plan.folder.glob(self._file(group, "*").name)):
                with np.load(path) as other:
                    space.free_scans += other["free"]
                    space.held_out_scans += other["held_out"]
                path.unlink()
            self._file(group, "table", "pkl").unlink(missing_ok=True)
            void.scatter(ids, space.void())
            if held_out_void is not None:
                held_out_void.scatter(ids, space.void(held_out=True))
            del space
