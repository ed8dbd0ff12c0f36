"""The voxels of the online free-space window (``LocalFreeSpace``'s): which ones, and the next
window's ``FreeSpace`` built from them.

A window holds the occupied voxels within reach of the sensor that are not decided yet. A
voxel's void flag only ever turns on (its tally and its neighbours' only grow, and ground known
below it stays known), so a voxel seen void is decided for good: it leaves the window even
while the sensor is near (a looping drive never leaves its block, and the movers' trails,
30-70 % of the voxels a 64-beam drive gains a scan once it has covered its block, are void a few
scans after they appear). A decided voxel that a new window tracks as a neighbour starts seen
free. What it loses against the batch pass: the persistence guard no longer counts the rays
through a voxel that is void already (``guard.add_free``), and the free voxels around a decided
one that no undecided voxel keeps tracked leave with it, so a voxel first occupied beside them
finds their tallies started again (the online map of the 1,000-scan simulated drive's first 250
scans: AA 91.29 against 91.70, docs/benchmarks.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace, dilate
from staticmap.integrator.keys import X_SHIFT, unpack_axes
from staticmap.integrator.voxels import lookup_sorted

# Keys dilated at once (a slab's copies cost ~390 B a key: 25 MB beside the two windows, where
# the batch pass's 2**18 cost 100 MB) and tracked keys matched at once (``common_rows``).
DILATE_CHUNK = 1 << 16
ROWS_CHUNK = 1 << 20


def voxels_in_reach(index, origin: np.ndarray, reach: float, size: float) -> tuple:
    """(keys, int32 ids) of the voxels of ``index`` (an ``AreaIndex``) whose centres lie within
    ``reach`` metres of ``origin`` in x and y."""
    side = (1 << index.bits) * size  # an area's square, metres
    offset = 1 << (X_SHIFT // 2 - 1)  # the packed coordinates' offset
    keys, ids = [np.zeros(0, np.int64)], [np.zeros(0, np.int32)]
    for code in index.codes():
        corner = (np.array([code >> 32, code & 0xFFFFFFFF]) << index.bits) - offset
        low = corner * size
        nearest = np.clip(origin[:2], low, low + side)
        if np.linalg.norm(nearest - origin[:2]) > reach:
            continue
        # The areas' corners reach beyond the circle (a 51 m area, up to 3x its area): the
        # voxels themselves, by their centres, an area at a time (the temporaries its own).
        area_keys, area_ids = index.area_keys(code)
        i, j, _ = unpack_axes(area_keys)
        dx, dy = (i + 0.5) * size - origin[0], (j + 0.5) * size - origin[1]
        near = dx * dx + dy * dy <= reach * reach
        keys.append(area_keys[near])
        ids.append(area_ids[near].astype(np.int32))
    return np.concatenate(keys), np.concatenate(ids)


@dataclass
class Window:
    """A new window: its FreeSpace and voxel ids; the rows of its tracked voxels (``rows``)
    that the old window tracked (at ``old_rows``); the rows of the old window's occupied voxels
    that it does not hold (``leaving``: their decisions are final); the old window's void flags
    when the new one was chosen (``old_void``, per old occupied voxel; None without one); the
    rows of its tracked voxels that are decided occupied voxels (``decided``: seen free by
    ``min_free_scans`` scans at least, whatever the tally they start with)."""

    space: FreeSpace
    ids: np.ndarray
    rows: np.ndarray
    old_rows: np.ndarray
    leaving: np.ndarray
    old_void: np.ndarray | None
    decided: np.ndarray

    def carry(self, old: FreeSpace | None) -> None:
        """The tallies into the new FreeSpace: the old window's where both track a voxel, and
        at least ``min_free_scans`` for the decided voxels it tracks as neighbours (their
        tallies left with them: a voxel first occupied beside one counts it seen free, as the
        batch pass would)."""
        tally = self.space.free_scans
        if old is not None:
            tally[self.rows] = old.free_scans[self.old_rows]
        tally[self.decided] = np.maximum(tally[self.decided], self.space.config.min_free_scans)


def next_window(
    keys: np.ndarray,
    ids: np.ndarray,
    config: IntegratorConfig,
    ground_keys: np.ndarray | None,
    old: tuple[FreeSpace, np.ndarray] | None,
    decided_keys: np.ndarray | None = None,
) -> Window:
    """``Window`` of the occupied ``keys`` (voxel ``ids``) less those the old window (``old``:
    its FreeSpace and ids, or None) finds void now. ``ground_keys``: the ground voxels in reach,
    decided ones too (they stay known surface for their tracked neighbours); ``decided_keys``:
    the voxels in reach decided before (void flags set). Sorted-array work
    that releases the GIL: in a thread while the scans go on into the old window, whose tallies
    it reads as they grow (a void flag read early is still right: they only turn on)."""
    empty = np.zeros(0, np.int32)
    old_void = None
    decided = [np.zeros(0, np.int64) if decided_keys is None else decided_keys]
    if old is not None:
        old_space, old_ids = old
        old_void = old_space.void()
        if old_void.any():
            undecided = ~np.isin(ids, old_ids[old_void], kind="table")  # a table of the ids
            decided.append(keys[~undecided])
            keys, ids = keys[undecided], ids[undecided]
    tracked = dilate(keys, config.pose_error, chunk=DILATE_CHUNK)
    if ground_keys is not None and len(ground_keys):
        ground_keys = ground_keys[lookup_sorted(tracked, ground_keys) >= 0]
    space = FreeSpace(keys, config, tracked=tracked, ground_keys=ground_keys, held_out=False)
    decided_rows = lookup_sorted(tracked, np.concatenate(decided))
    decided_rows = decided_rows[decided_rows >= 0].astype(np.int32)
    if old is None:
        return Window(space, ids, empty, empty, empty, None, decided_rows)
    rows, old_rows = common_rows(old_space.tracked, space.tracked)
    leaving = np.flatnonzero(~np.isin(old_ids, ids, kind="table"))
    return Window(space, ids, rows, old_rows, leaving, old_void, decided_rows)


def common_rows(old: np.ndarray, new: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(rows in ``new``, rows in ``old``) of the keys both sorted unique arrays hold, int32, a
    chunk of ``new`` at a time: the int64 positions follow the chunk, not the window (whole,
    they were four tracked-sized int64 arrays beside the two windows)."""
    rows, old_rows = [np.zeros(0, np.int32)], [np.zeros(0, np.int32)]
    if len(old):
        for start in range(0, len(new), ROWS_CHUNK):
            part = new[start : start + ROWS_CHUNK]
            at = np.searchsorted(old, part)
            np.minimum(at, len(old) - 1, out=at)
            both = old[at] == part
            rows.append((np.flatnonzero(both) + start).astype(np.int32))
            old_rows.append(at[both].astype(np.int32))
    return np.concatenate(rows), np.concatenate(old_rows)
