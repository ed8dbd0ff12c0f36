"""A scan's seen-free voxels from the block-table states, without keys, sorts or searches.

After the ray kernel (``rays.cast_rays``) the slots of the tracked voxels the scan's samples fell
in are ``SEEN``. Two compiled passes finish the scan:

* ``clear_near``: the (2 d_p + 1)^3 neighbourhood of each of the scan's hit voxels goes back
  from ``SEEN`` to ``TRACKED`` (a scan does not free voxels within d_p of its own hits), slot
  by slot through the same block lookup as the rays, a row of the cube (along z, at most two
  blocks) at a time; untracked slots (state 0) stay 0. This is the former "seen keys not in
  dilate(hits)" filter exactly, without the dilation's 125 shifted copies and their merge.
* ``collect_seen``: one pass over the states, 8 slots (a uint64) at a time, skips the words with
  no seen slot; in the others each seen slot adds 1 to its tracked voxel's tally and turns back
  to ``TRACKED``. The tally index comes from ``BlockSet.word_starts`` (built with the table):
  a word's first key index plus the tracked slots before the slot in its word. Seen slots
  that also carry ``OCCUPIED`` are listed (the guard's voxels).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from staticmap.integrator.blocks import BlockSet, _slot, _unpacked, block_number
from staticmap.integrator.keys import AXIS_STEPS

_Z_BITS = AXIS_STEPS[1].bit_length() - 1  # key >> _Z_BITS: the key's (x, y) column

OCCUPIED = 4  # state bit of the slots of occupied voxels (beside rays.TRACKED / SEEN)
_SEEN_BIT = 2  # rays.SEEN without rays.TRACKED
_SEEN_WORD = np.uint64(0x0202020202020202)  # the seen bit of 8 slots
_UNSEE_WORD = np.uint64(0xFDFDFDFDFDFDFDFD)


def set_bit(keys: np.ndarray, blocks: BlockSet, state: np.ndarray, bit: int) -> None:
    """``state[slot] |= bit`` at the slots of ``keys`` (keys of the table)."""
    _set_bit(np.ascontiguousarray(keys, np.int64), state, np.uint8(bit), blocks.bits,
             *blocks.lookup())


def clear_near(hit_keys: np.ndarray, radius: int, blocks: BlockSet, state: np.ndarray) -> None:
    """Tracked voxels within ``radius`` (per axis) of any of ``hit_keys`` back to TRACKED."""
    # Sorted: neighbouring hits come together (cache), duplicates and z runs are merged.
    _clear_near(np.sort(np.asarray(hit_keys, np.int64)), radius, state, blocks.bits,
                *blocks.lookup())


def collect_seen(state: np.ndarray, starts: np.ndarray, tally: np.ndarray,
                 buffer: np.ndarray) -> np.ndarray:
    """Add 1 to ``tally`` (per key) of every seen slot, set them back to TRACKED; returns the
    key indices of the seen slots marked OCCUPIED (a view of ``buffer``, in slot order)."""
    found = _collect(state.view(np.uint64), state, starts, tally, buffer)
    return buffer[:found]


@njit(cache=True, nogil=True)
def _set_bit(keys, state, bit, bits, dense, low, padded, grid, block_keys, count):
    for key in keys:
        i, j, k = _unpacked(key)
        state[_slot(i, j, k, bits, dense, low, padded, grid, block_keys, count)] |= bit


@njit(cache=True, nogil=True)
def _clear_near(hit_keys, radius, state, bits, dense, low, padded, grid, block_keys, count):
    local = (1 << bits) - 1
    keep = np.uint8(0xFF ^ _SEEN_BIT)
    n = 0
    while n < len(hit_keys):
        # Sorted keys: a run of hits in one z column whose neighbourhoods touch along z is
        # one z interval (walls, poles, the sides of cars), cleared once per row.
        i, j, first = _unpacked(hit_keys[n])
        last = first
        n += 1
        while n < len(hit_keys) and (hit_keys[n] >> _Z_BITS) == (hit_keys[n - 1] >> _Z_BITS):
            k = _unpacked(hit_keys[n])[2]
            if k - radius > last + radius + 1:
                break
            last = k
            n += 1
        for a in range(i - radius, i + radius + 1):
            for b in range(j - radius, j + radius + 1):
                row = ((a & local) << (2 * bits)) | ((b & local) << bits)
                c = first - radius
                while c <= last + radius:  # the row's part in one block, then the next block
                    stop = min(last + radius, c | local)
                    number = block_number(a >> bits, b >> bits, c >> bits, dense, low, padded,
                                          grid, block_keys, count)
                    base = (number << (3 * bits)) | row
                    for z in range(c, stop + 1):
                        state[base | (z & local)] &= keep
                    c = stop + 1


@njit(cache=True, nogil=True)
def _collect(words, state, starts, tally, buffer):
    found = 0
    for w in range(len(words)):
        word = words[w]
        if word & _SEEN_WORD == 0:
            continue
        index = starts[w]
        for s in range(8 * w, 8 * w + 8):
            value = state[s]
            if value & _SEEN_BIT:  # only tracked slots are ever seen
                tally[index] += 1
                if value & OCCUPIED:
                    buffer[found] = index
                    found += 1
            index += value & 1  # rays.TRACKED: the next tracked voxel's index
        words[w] = word & _UNSEE_WORD
    return found
