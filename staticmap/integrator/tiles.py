"""The free-space pass over spatial tiles of the map, a group of tiles at a time.

The tracked voxels of the whole map (the occupied ones dilated by d_p), their tallies and the
block table cost a few hundred bytes per map voxel: a drive through new streets would need
them all at once at its end. Instead the occupied voxels are grouped by xy tile, tiles into
groups of at most ``free_space_tile_voxels`` voxels (in z-order, cut where a group would
spread over empty space: ``_group``), and
each group gets a ``FreeSpace`` of its own voxels (dilated within the group: neighbours across
its border are tracked in both groups) and the rays of the scans whose origin lies within
``free_space_range`` of it (no other ray reaches its tracked voxels).

Every tally of a tracked voxel only depends on the voxel and the scans cast, so a voxel's void
flag is the one-pass flag. A tile is a square of guard cells (the cell of a voxel is taken by
its centre, as the guard does), so each cell's occupied voxels are in one group: the guard's
seen-free count of a scan (once per cell) is counted in that group alone, as in one pass.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.integrator.areas import AreaIndex
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.guard import PersistenceGuard
from staticmap.integrator.keys import unpack_axes

TILE_CELL_BITS = 6  # tiles of 64 x 64 guard cells: 19.2 m with 0.3 m cells
CHUNK_VOXELS = 1 << 20  # voxels given a tile at once (bounds the temporaries)
SPREAD = 4  # a group's box of tiles may hold this many times its tiles ...
MIN_BOX_TILES = 64  # ... or 8 x 8 tiles (154 m: wider than the sensor's reach, few border casts)


class FreeSpacePlan:
    """Which voxels and which scans each group holds, and the chunks of scans to claim."""

    def __init__(
        self,
        config: IntegratorConfig,
        index: AreaIndex,
        guard: PersistenceGuard,
        origins: np.ndarray,
        folder: Path,
        chunk_scans: int,
    ):
        self.folder = Path(folder)  # where each process leaves the tallies of its groups
        self.shared = False  # another process casts too (``FreeSpaceCaster.save_setup``)
        self.config, self.guard = config, guard
        tiles, counts, self.area_tiles = self._count_tiles(index, config, guard)
        groups_of_tiles = _group(tiles, counts, config.free_space_tile_voxels)
        self.count = int(groups_of_tiles.max()) + 1 if len(tiles) else 1
        # The group of each tile (no per-voxel array: a group's voxels come from its areas).
        self.tiles, self.tile_group = tiles, groups_of_tiles
        self.scans = [
            _reaching(tiles[groups_of_tiles == g], origins, config, guard)
            for g in range(self.count)
        ]
        # Chunk c: (group, first, stop) positions into that group's scans; group-major.
        self.chunks = [
            (g, start, min(start + chunk_scans, len(scans)))
            for g, scans in enumerate(self.scans)
            for start in range(0, len(scans), chunk_scans)
        ]

    @staticmethod
    def _count_tiles(index: AreaIndex, config, guard) -> tuple[np.ndarray, np.ndarray, dict]:
        """Sorted tile codes of the map, the occupied voxels in each, and the tiles of each
        area of the index (read an area at a time)."""
        found: dict[int, int] = {}
        area_tiles: dict[int, np.ndarray] = {}
        for area in index.codes():
            keys, _ids = index.area_keys(area)
            codes, counts = np.unique(_tiles(keys, config, guard), return_counts=True)
            area_tiles[area] = codes
            for code, count in zip(codes.tolist(), counts.tolist()):
                found[code] = found.get(code, 0) + count
        tiles = np.array(sorted(found), np.int64)
        return tiles, np.array([found[t] for t in tiles.tolist()], np.int64), area_tiles

    def members(self, index: AreaIndex, group: int) -> tuple[np.ndarray, np.ndarray]:
        """(sorted keys, voxel ids) of the group's occupied voxels, from the areas that hold
        its tiles."""
        if self.count == 1:  # the areas make room for their copy (the caster drops them)
            return index.sorted_keys(release=True)
        tiles = self.tiles[self.tile_group == group]
        keys, ids = [], []
        for area, area_tiles in self.area_tiles.items():
            if np.isin(area_tiles, tiles).any():
                area_keys, area_ids = index.area_keys(area)
                inside = np.isin(_tiles(area_keys, self.config, self.guard), tiles)
                keys.append(area_keys[inside])
                ids.append(area_ids[inside])
        keys = np.concatenate(keys) if keys else np.empty(0, np.int64)
        ids = np.concatenate(ids) if ids else np.empty(0, np.int32)
        order = np.argsort(keys, kind="stable")
        return keys[order], ids[order]

    def chunk(self, number: int) -> tuple[int, np.ndarray]:
        """(group, scan positions) of chunk ``number``."""
        group, start, stop = self.chunks[number]
        return group, self.scans[group][start:stop]


_TILE_OFFSET = 1 << 30  # (i + offset) << 32 fits int64


def _tiles(keys: np.ndarray, config: IntegratorConfig, guard: PersistenceGuard) -> np.ndarray:
    """Tile code of each voxel, ``CHUNK_VOXELS`` at a time (the temporaries)."""
    codes = np.empty(len(keys), np.int64)
    for start in range(0, len(keys), CHUNK_VOXELS):
        codes[start : start + CHUNK_VOXELS] = _tile_codes(
            keys[start : start + CHUNK_VOXELS], config, guard
        )
    return codes


def _tile_codes(keys: np.ndarray, config: IntegratorConfig, guard: PersistenceGuard) -> np.ndarray:
    """Tile code of each voxel: its guard cell's (i, j) over 2**TILE_CELL_BITS, packed."""
    centres = [(c + 0.5) * config.voxel_size for c in unpack_axes(keys)]
    cells = unpack_axes(guard.cell_keys(np.stack(centres, axis=1)))
    i, j = (c >> TILE_CELL_BITS for c in cells[:2])
    return ((i + _TILE_OFFSET) << 32) | (j + _TILE_OFFSET)


def _tile_axes(tiles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    return (tiles >> 32) - _TILE_OFFSET, (tiles & 0xFFFFFFFF) - _TILE_OFFSET


def _group(tiles: np.ndarray, counts: np.ndarray, budget: int) -> np.ndarray:
    """Group number of each tile: tiles in z-order, a new group when the budget is full or
    when the next tile would spread the group's box over more than ``SPREAD`` times its tiles
    (at least ``MIN_BOX_TILES``): the block table's grid covers the group's box, 5 bytes a
    0.8 m block, so a group of distant tiles (z-order jumps across a gap) would pay for the
    empty space between them. A tile over the budget is a group of its own."""
    if not len(tiles):
        return np.zeros(0, np.int64)
    i, j = _tile_axes(tiles)
    order = np.argsort(_morton(i - i.min(), j - j.min()), kind="stable")
    groups = np.empty(len(tiles), np.int64)
    group, filled, members, box = 0, 0, 0, None
    for tile, count in zip(order.tolist(), counts[order].tolist()):
        ti, tj = int(i[tile]), int(j[tile])
        grown_box = (
            (ti, ti, tj, tj)
            if box is None
            else (min(box[0], ti), max(box[1], ti), min(box[2], tj), max(box[3], tj))
        )
        area = (grown_box[1] - grown_box[0] + 1) * (grown_box[3] - grown_box[2] + 1)
        if filled and (
            filled + count > budget or area > max(MIN_BOX_TILES, SPREAD * (members + 1))
        ):
            group, filled, members, grown_box = group + 1, 0, 0, (ti, ti, tj, tj)
        groups[tile] = group
        filled, members, box = filled + count, members + 1, grown_box
    return groups


def _morton(i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """Z-order code of non-negative (i, j) below 2**31."""
    code = np.zeros(len(i), np.int64)
    for bit in range(31):
        code |= ((i >> bit) & 1) << (2 * bit + 1) | ((j >> bit) & 1) << (2 * bit)
    return code


def _reaching(
    tiles: np.ndarray, origins: np.ndarray, config: IntegratorConfig, guard: PersistenceGuard
) -> np.ndarray:
    """Positions of the scans whose rays can reach a tracked voxel of these tiles: the xy
    distance from the origin to a tile's square (grown by d_p voxels and a voxel of rounding)
    within free_space_range (the samples' reach)."""
    origins = np.asarray(origins, np.float64).reshape(-1, 3)
    if not len(tiles):
        return np.arange(len(origins))
    edge = guard.config.cell_size * (1 << TILE_CELL_BITS)
    grow = (config.pose_error + 2) * config.voxel_size
    i, j = _tile_axes(tiles)
    reach = np.zeros(len(origins), bool)
    for start in range(0, len(tiles), 256):  # origins x tiles distances, a block at a time
        low = np.stack([i[start : start + 256], j[start : start + 256]], 1) * edge - grow
        high = low + edge + 2 * grow
        xy = origins[:, None, :2]
        gap = np.maximum(np.maximum(low[None] - xy, xy - high[None]), 0.0)
        reach |= (np.hypot(gap[..., 0], gap[..., 1]) <= config.free_space_range + grow).any(1)
    return np.flatnonzero(reach)
