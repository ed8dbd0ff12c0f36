"""The voxels of the online free-space window (``LocalFreeSpace``'s): which ones, and the next
window's ``FreeSpace`` built from them.

A window holds the occupied voxels within reach of the sensor that are not decided yet. A
voxel's void flag only ever turns on (its tally and its neighbours' only grow, and ground known
below it stays known), so a voxel seen void is decided for good: it leaves the window even
while the sensor is near (a looping drive never leaves its block, and the movers' trails,
30-70 % of the voxels a 64-beam drive gains a scan once it has covered its block, are void a few
scans after they appear). What it loses against the batch pass: the persistence guard no longer
counts the rays through a voxel that is void already (``guard.add_free``), and a voxel that is
first occupied beside a decided one finds that neighbour's tally started again.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.freespace import FreeSpace, dilate
from staticmap.integrator.keys import X_SHIFT, unpack_axes
from staticmap.integrator.voxels import lookup_sorted


def voxels_in_reach(index, origin: np.ndarray, reach: float, size: float) -> tuple:
    """(keys, int32 ids) of the voxels of ``index`` (an ``AreaIndex``) whose centres lie within
    ``reach`` metres of ``origin`` in x and y."""
    side = (1 << index.bits) * size  # an area's square, metres
    offset = 1 << (X_SHIFT // 2 - 1)  # the packed coordinates' offset
    parts = []
    for code in index.codes():
        corner = (np.array([code >> 32, code & 0xFFFFFFFF]) << index.bits) - offset
        low = corner * size
        nearest = np.clip(origin[:2], low, low + side)
        if np.linalg.norm(nearest - origin[:2]) <= reach:
            parts.append(index.area_keys(code))
    if not parts:
        return np.zeros(0, np.int64), np.zeros(0, np.int32)
    keys = np.concatenate([k for k, _ in parts])
    ids = np.concatenate([i for _, i in parts]).astype(np.int32)
    # The areas' corners reach beyond the circle (a 51 m area, up to 3x its area): the
    # voxels themselves, by their centres.
    i, j, _ = unpack_axes(keys)
    dx, dy = (i + 0.5) * size - origin[0], (j + 0.5) * size - origin[1]
    near = dx * dx + dy * dy <= reach * reach
    return keys[near], ids[near]


@dataclass
class Window:
    """A new window: its FreeSpace and voxel ids; the rows of its tracked voxels (``rows``)
    that the old window tracked (at ``old_rows``); the rows of the old window's occupied voxels
    that it does not hold (``leaving``: their decisions are final); the old window's void flags
    when the new one was chosen (``old_void``, per old occupied voxel; None without one)."""

    space: FreeSpace
    ids: np.ndarray
    rows: np.ndarray
    old_rows: np.ndarray
    leaving: np.ndarray
    old_void: np.ndarray | None


def next_window(
    keys: np.ndarray,
    ids: np.ndarray,
    config: IntegratorConfig,
    ground_keys: np.ndarray | None,
    old: tuple[FreeSpace, np.ndarray] | None,
) -> Window:
    """``Window`` of the occupied ``keys`` (voxel ``ids``) less those the old window (``old``:
    its FreeSpace and ids, or None) finds void now. ``ground_keys``: the ground voxels in reach,
    decided ones too (they stay known surface for their tracked neighbours). Sorted-array work
    that releases the GIL: in a thread while the scans go on into the old window, whose tallies
    it reads as they grow (a void flag read early is still right: they only turn on)."""
    empty = np.zeros(0, np.int64)
    old_void = None
    if old is not None:
        old_space, old_ids = old
        old_void = old_space.void()
        decided = old_ids[old_void]
        if len(decided):
            undecided = ~np.isin(ids, decided)
            keys, ids = keys[undecided], ids[undecided]
    tracked = dilate(keys, config.pose_error)
    if ground_keys is not None and len(ground_keys):
        ground_keys = ground_keys[lookup_sorted(tracked, ground_keys) >= 0]
    space = FreeSpace(keys, config, tracked=tracked, ground_keys=ground_keys, held_out=False)
    if old is None:
        return Window(space, ids, empty, empty, empty, None)
    rows, old_rows = empty, empty
    old_tracked = old_space.tracked
    if len(old_tracked) and len(space.tracked):
        at = np.minimum(np.searchsorted(old_tracked, space.tracked), len(old_tracked) - 1)
        both = old_tracked[at] == space.tracked
        rows, old_rows = np.flatnonzero(both), at[both]
    leaving = np.flatnonzero(~np.isin(old_ids, ids))
    return Window(space, ids, rows, old_rows, leaving, old_void)
