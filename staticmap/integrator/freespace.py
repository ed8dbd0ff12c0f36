"""Free-space evidence: voxels that rays of other scans pass through (DUFOMap's void space).

Only the occupied voxels and their d_p neighbourhood are tracked, so memory follows the map.
A scan does not free voxels within d_p of its own hits (pose error). An occupied voxel is void
when at least ``min_free_scans`` scans saw it free and every voxel of its d_p neighbourhood
was seen free too: unknown space (under the ground, inside walls) is dilated by d_p, so grazing
rays do not erase surfaces.

Held-out scans count in a separate tally (``held_out_scans``) that the removal never reads:
their rays give a label-free ghost estimate of the map the other scans' rays cleaned.
"""

from __future__ import annotations

import pickle
from pathlib import Path

import numpy as np

from mambamos.files.atomic import atomic_open
from staticmap.integrator.blocks import BlockSet
from staticmap.integrator.config import IntegratorConfig
from staticmap.integrator.keys import (
    AXIS_STEPS,
    X_SHIFT,
    neighbour_offsets,
    neighbour_steps,
    unpack_axes,
)
from staticmap.integrator.rays import GROUND, cast_rays
from staticmap.integrator.seen import OCCUPIED, clear_near, collect_seen, set_bit
from staticmap.integrator.voxels import grown, lookup_sorted, with_room

DILATE_CHUNK = 1 << 18  # input keys dilated at once: the copies of a whole map cost ~390 B a key


def dilate(keys: np.ndarray, radius: int) -> np.ndarray:
    """Sorted unique keys of the (2r+1)^3 neighbourhoods of ``keys``.

    In slabs of x (the keys' most significant field): the output keys of the slab [low, high)
    come from the input keys with x in [low - r, high + r), a contiguous run of the sorted
    input, so each slab is dilated alone and the slabs' outputs, disjoint and in order, are
    appended to one array grown in place: the temporaries follow the slab, not the map.
    """
    keys = np.unique(keys)
    if not radius or len(keys) <= DILATE_CHUNK:
        return _dilate(keys, radius)
    x = keys >> X_SHIFT  # monotone in the key (the packed coordinates are non-negative)
    out, size = np.empty(0, np.int64), 0
    low, position = int(x[0]) - radius, 0
    while position < len(keys):
        stop = min(position + DILATE_CHUNK, len(keys))
        high = int(x[stop]) if stop < len(keys) else int(x[-1]) + radius + 1
        high = max(high, int(x[position]) + 1)  # a slab holds at least one x
        stop = int(np.searchsorted(x, high))
        first, last = np.searchsorted(x, [low - radius, high + radius])
        part = _dilate(keys[first:last], radius)
        part = part[np.searchsorted(part, low << X_SHIFT) : np.searchsorted(part, high << X_SHIFT)]
        out = with_room(out, size + len(part))
        out[size : size + len(part)] = part
        size += len(part)
        low, position = high, stop
    return grown(out, size)  # the spare capacity back (realloc)


def _dilate(keys: np.ndarray, radius: int) -> np.ndarray:
    """``dilate`` of sorted unique keys, all at once.

    One axis at a time (the cube is a product of three segments): each step merges 2r+1
    shifted copies of its sorted input. The copies are sorted runs, which a stable sort
    (timsort) merges in O(n log(2r+1)) instead of sorting from scratch: 2-3x faster than
    ``np.unique`` at d_p = 2, the setting of every build with estimated poses.
    """
    for step in AXIS_STEPS if radius else ():
        merged = np.concatenate([keys + d * step for d in range(-radius, radius + 1)])
        merged.sort(kind="stable")  # in place: one copy of the 2r+1 copies, not two
        keys = merged[np.r_[True, merged[1:] != merged[:-1]]]
    return keys


class FreeSpace:
    def __init__(
        self,
        occupied_keys: np.ndarray,
        config: IntegratorConfig,
        cast: bool = True,
        tracked: np.ndarray | None = None,
        ground_keys: np.ndarray | None = None,
    ):
        """``cast`` False: only the tracked voxels and their tallies (to decide ``void`` from
        tallies cast elsewhere), no block table. ``tracked``: ``dilate(occupied_keys,
        config.pose_error)`` when the caller has it (another process computed it).
        ``ground_keys``: the occupied voxels that hold ground (cleared only from below)."""
        self.config = config
        self.occupied = occupied_keys  # key per voxel id
        self.tracked = dilate(occupied_keys, config.pose_error) if tracked is None else tracked
        self.free_scans = np.zeros(len(self.tracked), np.int32)
        self.held_out_scans = np.zeros(len(self.tracked), np.int32)
        # Per tracked voxel: holds ground. Known surface, not unknown space: it counts as seen
        # in its neighbours' d_p test (``ground.known_surface``).
        self.ground = np.zeros(len(self.tracked), bool)
        if ground_keys is not None and len(ground_keys):
            self.ground[lookup_sorted(self.tracked, np.asarray(ground_keys, np.int64))] = True
        if cast:
            # Tells tracked samples apart without a search; its word starts: slot -> tally.
            self.blocks = BlockSet(self.tracked, word_starts=True)
            # A state per block-table slot (rays.TRACKED where it holds a tracked voxel, plus
            # seen.OCCUPIED where an occupied one): a scan's tracked samples are deduplicated
            # by marking them SEEN, not by sorting (no slot SEEN between scans). In the table's
            # own bytes (rays.TRACKED is 1, a True byte): no second byte a slot.
            self._state = self.blocks.take_table()
            set_bit(occupied_keys, self.blocks, self._state, OCCUPIED)
            if ground_keys is not None and len(ground_keys):
                set_bit(ground_keys, self.blocks, self._state, GROUND)
            self._found = np.empty(len(occupied_keys), np.int32)  # a scan's seen occupied

    def save_table(self, path: Path) -> None:
        """The tracked keys and the block table with its states (no scan cast yet), for
        another process's FreeSpace of the same voxels (``with_table``)."""
        with atomic_open(path, "wb") as handle:  # the keys first: ``saved_tracked`` stops there
            pickle.dump(self.tracked, handle, protocol=pickle.HIGHEST_PROTOCOL)
            pickle.dump((self.blocks, self._state), handle, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def saved_tracked(path: Path) -> np.ndarray:
        """The tracked keys of ``save_table``'s file (for a FreeSpace that only decides)."""
        with open(path, "rb") as handle:
            return pickle.load(handle)

    @classmethod
    def with_table(
        cls, path: Path, occupied_keys: np.ndarray, config: IntegratorConfig
    ) -> FreeSpace:
        """The FreeSpace of ``occupied_keys`` from ``save_table``'s file: no dilation, no
        table to build (about 0.01 against 0.3-0.5 CPU s for 2.9 M tracked voxels)."""
        with open(path, "rb") as handle:
            tracked = pickle.load(handle)
            blocks, state = pickle.load(handle)
        space = cls(occupied_keys, config, cast=False, tracked=tracked)
        space.blocks, space._state = blocks, state
        space.ground = space._ground_of_state()
        space._found = np.empty(len(occupied_keys), np.int32)
        return space

    def _ground_of_state(self) -> np.ndarray:
        """Per tracked voxel: its slot carries the GROUND bit (a table read from a file)."""
        slots = self.blocks.slots(*unpack_axes(self.tracked))
        return (self._state[slots] & GROUND) > 0

    def add_scan(
        self,
        origin: np.ndarray,
        points: np.ndarray,
        hit_keys: np.ndarray,
        held_out: bool = False,
        extra: np.ndarray | None = None,
    ) -> np.ndarray:
        """Count the tracked voxels this scan's rays see free (not within d_p of its own
        hits, ``hit_keys``), in the held-out tally when ``held_out``; returns the keys of the
        occupied voxels among them (in no particular order: the guard's). ``extra``: each
        ray's end tolerance in metres (``tolerance.end_tolerance``)."""
        cast_rays(origin, points, self.config, self.blocks, self._state, extra)
        clear_near(hit_keys, self.config.pose_error, self.blocks, self._state)
        tally = self.held_out_scans if held_out else self.free_scans
        found = collect_seen(self._state, self.blocks.word_starts, tally, self._found)
        return self.tracked[found]

    def void(self, held_out: bool = False, rows: np.ndarray | None = None) -> np.ndarray:
        """Per occupied voxel id (of those at ``rows`` of the occupied keys, when given): seen
        through by enough scans, with a seen-free neighbourhood (by the held-out scans' rays
        alone when ``held_out``)."""
        tally = self.held_out_scans if held_out else self.free_scans
        occupied = self.occupied if rows is None else self.occupied[rows]
        own = tally[lookup_sorted(self.tracked, occupied)]
        void = own >= self.config.min_free_scans
        radius = self.config.pose_error
        # The ground under a voxel is known surface (``ground.known_surface``): it counts
        # as seen in the voxel's test, the ground beside or above it does not.
        below = neighbour_steps(radius, include_centre=False)[:, 2] < 0
        below &= self.config.ground.known_surface
        if radius:
            candidates = np.flatnonzero(void)
            offsets = neighbour_offsets(radius, include_centre=False)
            need = self.config.free_neighbours * len(offsets)
            seen = np.zeros(len(candidates), np.int32)
            for done, (offset, under) in enumerate(zip(offsets, below), start=1):
                around = lookup_sorted(self.tracked, occupied[candidates] + offset)
                seen += (tally[around] > 0) | (self.ground[around] & under)
                # Drop candidates that can no longer reach ``need`` with the offsets left:
                # most fail early (unknown space under the ground), so the 124 lookups of
                # d_p = 2 shrink to a few on most candidates. Same result as counting all.
                alive = seen + (len(offsets) - done) >= need
                candidates, seen = candidates[alive], seen[alive]
            void[:] = False
            void[candidates] = seen >= need
        return void
