"""The per-voxel flags of the decision, in pages: what the free-space pass, the guard and MOS say.

* ``void``, ``held_out_void``: seen free by the removal's scans, by the held-out scans (the
  free-space pass, ``FreeSpaceCaster.finish``);
* ``guarded``: persistently hit in place (``PersistenceGuard.persistent``), decided per area;
* ``ground``: how many scans had a ground point (the build's segmenter) in the voxel, counted
  as the scans come (at most 255): the free-space pass clears voxels with one or more only
  from below (``rays.GROUND``), and MOS needs more evidence in voxels with
  ``ground.mos_scans`` or more;
* ``mos``: some point of the voxel is flagged moving by the labeler, set as the log-odds
  arrive. The map only asks the guard about such points (moving = mos & ~guarded | void; the
  report counts mos & guarded), so the build decides the guard for those voxels alone;
  ``everywhere`` decides it for every voxel (the pseudo-labels use it without MOS).

Each is a ``PagedArray`` of bools over voxel ids, its idle pages in the work folder.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from staticmap.integrator.areas import AreaIndex
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.guard import PersistenceGuard
from staticmap.integrator.pages import PagedArray

logger = logging.getLogger(__name__)


class VoxelFlags:
    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.pages: dict[str, PagedArray] = {}
        self.mos = PagedArray(bool, self.folder, "mos_voxels")
        self.ground = PagedArray(np.uint8, self.folder, "ground_voxels")
        self.guard_everywhere = False  # whether ``guarded`` was decided for every voxel

    def __contains__(self, name: str) -> bool:
        return name in self.pages

    def new(self, name: str, voxels: int) -> PagedArray:
        """New pages, all False, for flag ``name`` (its former pages removed)."""
        for old in self.folder.glob(f"{name}_*.npy"):
            old.unlink()
        self.pages[name] = PagedArray(bool, self.folder, name)
        self.pages[name].resize(voxels)
        return self.pages[name]

    def drop(self, name: str) -> None:
        self.pages.pop(name, None)

    def whole(self, name: str) -> np.ndarray | None:
        """Flag ``name`` for every voxel id (small maps, tests, the pseudo-labels)."""
        return self.pages[name].to_array() if name in self.pages else None

    def of(self, name: str, voxel: np.ndarray) -> np.ndarray:
        """Flag ``name`` of these voxels (False where it was never set)."""
        if name not in self.pages:
            return np.zeros(len(voxel), bool)
        return self.pages[name].gather(voxel)

    def mark_mos(self, voxel: np.ndarray, flagged: np.ndarray, voxels: int) -> None:
        """The voxels of the points MOS flags (``flagged``, per point) hold a flagged point."""
        self.mos.resize(voxels)
        chosen = np.asarray(voxel)[np.asarray(flagged, bool)]
        if len(chosen):
            self.mos.scatter(chosen, True)

    def mark_ground(self, voxel: np.ndarray, ground: np.ndarray, voxels: int) -> None:
        """One scan more with ground in the voxels of its ground points (``ground``, per
        point)."""
        self.ground.resize(voxels)
        chosen = np.unique(np.asarray(voxel)[np.asarray(ground, bool)])
        if len(chosen):
            counts = self.ground.gather(chosen)
            self.ground.scatter(chosen, np.minimum(counts.astype(np.int64) + 1, 255))

    def ground_scans(self, voxel: np.ndarray) -> np.ndarray:
        """Scans with ground in these voxels (0 beyond the voxels marked so far)."""
        voxel = np.asarray(voxel, np.int64)
        found = np.zeros(len(voxel), np.uint8)
        inside = voxel < len(self.ground)
        if inside.any():
            found[inside] = self.ground.gather(voxel[inside])
        return found

    def advance(self) -> None:
        self.mos.advance()
        self.ground.advance()

    def all_pages(self) -> list[PagedArray]:
        return [self.mos, self.ground, *self.pages.values()]

    def decide_guard(
        self,
        index: AreaIndex,
        guard: PersistenceGuard,
        config: IntegratorConfig,
        everywhere: bool = False,
    ) -> PagedArray:
        """``guarded``, an area of the index at a time: for the voxels holding a point MOS
        flags (the only ones the map and the report ask about), or for every voxel when
        ``everywhere``; nothing is guarded before a free-space pass (``void``)."""
        guarded = self.new("guarded", len(index))
        self.guard_everywhere = everywhere
        if not config.guard.enabled or "void" not in self:
            return guarded
        asked = 0
        self.mos.resize(len(index))
        for area in index.codes():
            keys, ids = index.area_keys(area)
            if not everywhere:
                flagged = self.mos.gather(ids)
                keys, ids = keys[flagged], ids[flagged]
            asked += len(ids)
            if len(ids):
                guarded.scatter(ids, guard.persistent(keys, config.voxel_size))
        logger.info(
            "persistence guard: %d of %d voxels persistent (%d asked)",
            guarded.sum(),
            len(index),
            asked,
        )
        return guarded
