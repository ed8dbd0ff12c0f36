"""The free-space pass over the saved scans, shared by two processes when there are two.

Every scan adds to three tallies: the tracked voxels it saw free (``FreeSpace``), the same for
held-out scans, and the guard's cells it saw into without a hit. All three are sums over
scans, so the scans can be cast in any order and by any process: the build and the labeler
process (once it has labelled every scan) claim small chunks of scans from one shared
counter until none is left, and the tallies are added up. The result is the one-process
result, exactly.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace
from staticmap.integrator.guard import PersistenceGuard
from staticmap.integrator.store import read_points
from staticmap.integrator.voxels import VoxelIndex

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


class FreeSpaceCaster:
    """Casts the rays of saved scans (``ScanStore`` files, ``origins`` in the same order) into
    the tallies of one process."""

    def __init__(self, config: IntegratorConfig, keys: np.ndarray, index: VoxelIndex,
                 guard: PersistenceGuard, origins: np.ndarray):
        self.config, self.keys, self.index, self.guard = config, keys, index, guard
        self.origins = np.asarray(origins, np.float64).reshape(-1, 3)
        self.guard.clear_free()
        self.space = FreeSpace(keys, config)

    @staticmethod
    def save_setup(path: Path, config: IntegratorConfig, keys: np.ndarray, index: VoxelIndex,
                   guard: PersistenceGuard, origins: np.ndarray) -> Path:
        """What another process needs to build the same caster (``from_setup``)."""
        with open(path, "wb") as handle:
            pickle.dump((config, keys, index, guard, origins), handle,
                        protocol=pickle.HIGHEST_PROTOCOL)
        return path

    @classmethod
    def from_setup(cls, path: Path) -> FreeSpaceCaster:
        with open(path, "rb") as handle:
            return cls(*pickle.load(handle))

    def cast(self, files: list[Path], held_out: list[bool], claims: LocalClaims,
             progress=None) -> int:
        """Cast the scans of every chunk this process claims; returns the scans cast."""
        chunks = -(-len(files) // CHUNK_SCANS)
        cast = 0
        while (chunk := claims.claim(chunks)) is not None:
            for position in range(chunk * CHUNK_SCANS, min(len(files), (chunk + 1) * CHUNK_SCANS)):
                points, voxel = read_points(files[position])  # one scan, memory-mapped
                origin = self.origins[position]
                seen = self.space.add_scan(origin, points, self.keys[voxel], held_out[position])
                if not held_out[position]:  # occupied voxels seen free: something was, is not
                    seen = seen[self.index.lookup(seen) >= 0]
                    self.guard.add_free(points, seen, self.config.voxel_size)
                cast += 1
                if progress is not None:
                    progress.update(1)
        return cast

    def tallies(self) -> dict[str, np.ndarray]:
        return {"free": self.space.free_scans, "held_out": self.space.held_out_scans,
                "guard": self.guard.free_scans}

    def add(self, tallies: dict[str, np.ndarray]) -> None:
        """Add another process's tallies (same setup) to this one's."""
        self.space.free_scans += tallies["free"]
        self.space.held_out_scans += tallies["held_out"]
        self.guard.free_scans += tallies["guard"]
