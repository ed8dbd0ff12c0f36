"""A scan's seen-free voxels from the block-table states, without keys, sorts or searches.

After the ray kernel (``rays.cast_rays``) the slots of the tracked voxels the scan's samples fell
in are ``SEEN``. Two compiled passes finish the scan:

* ``clear_near``: the (2 d_p + 1)^3 neighbourhood of each of the scan's hit voxels goes back
  from ``SEEN`` to ``TRACKED`` (a scan does not free voxels within d_p of its own hits): the
  hits sorted, a z run of them as one box, one block lookup per block the box meets and one
  masked uint64 per row of 8 slots; untracked slots (state 0) stay 0. This is the former
  "seen keys not in dilate(hits)" filter exactly, without the dilation's 125 shifted copies
  and their merge.
* ``collect_seen``: one pass over the states, 8 slots (a uint64) at a time, skips the words with
  no seen slot; in the others each seen slot adds 1 to its tracked voxel's tally and turns back
  to ``TRACKED``. The tally index comes from ``BlockSet.word_starts`` (built with the table):
  a word's first key index plus the tracked slots before the slot in its word. Seen slots
  that also carry ``OCCUPIED`` are listed (the guard's voxels).
"""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel
from staticmap.integrator.blocks import BlockSet, _slot, _unpacked, block_number
from staticmap.integrator.keys import AXIS_STEPS

_Z_BITS = AXIS_STEPS[1].bit_length() - 1  # key >> _Z_BITS: the key's (x, y) column

OCCUPIED = 4  # state bit of the slots of occupied voxels (beside rays.TRACKED / SEEN)
_SEEN_BIT = 2  # rays.SEEN without rays.TRACKED
_SEEN_WORD = np.uint64(0x0202020202020202)  # the seen bit of 8 slots
_UNSEE_WORD = np.uint64(0xFDFDFDFDFDFDFDFD)


def set_bit(keys: np.ndarray, blocks: BlockSet, state: np.ndarray, bit: int) -> None:
    """``state[slot] |= bit`` at the slots of ``keys`` (keys of the table)."""
    _set_bit(
        np.ascontiguousarray(keys, np.int64), state, np.uint8(bit), blocks.bits, *blocks.lookup()
    )


def clear_near(hit_keys: np.ndarray, radius: int, blocks: BlockSet, state: np.ndarray) -> None:
    """Tracked voxels within ``radius`` (per axis) of any of ``hit_keys`` back to TRACKED."""
    if blocks.bits < 3:  # rows of 8 slots or more: a row's part of a block is in one word
        raise ValueError("clear_near needs blocks of 8 voxels a side or more")
    # Sorted: neighbouring hits come together (cache), duplicates and z runs are merged.
    _clear_near(
        np.sort(np.asarray(hit_keys, np.int64)),
        radius,
        state.view(np.uint64),
        blocks.bits,
        *blocks.lookup(),
    )


def collect_seen(
    state: np.ndarray, starts: np.ndarray, tally: np.ndarray, buffer: np.ndarray
) -> np.ndarray:
    """Add 1 to ``tally`` (per key) of every seen slot, set them back to TRACKED; returns the
    key indices of the seen slots marked OCCUPIED (a view of ``buffer``, in slot order)."""
    found = _collect(state.view(np.uint64), state, starts, tally, buffer)
    return buffer[:found]


@kernel
def _set_bit(keys, state, bit, bits, dense, low, padded, grid, block_keys, count):
    for key in keys:
        i, j, k = _unpacked(key)
        state[_slot(i, j, k, bits, dense, low, padded, grid, block_keys, count)] |= bit


@kernel
def _seen_bytes(first, last):
    """The seen bits of bytes ``first`` to ``last`` (0 to 7) of a uint64."""
    ones = np.uint64(0xFFFFFFFFFFFFFFFF)
    return ((ones >> np.uint64(8 * (7 - last))) & (ones << np.uint64(8 * first))) & _SEEN_WORD


@kernel
def _clear_box(a0, a1, b0, b1, c0, c1, words, bits, dense, low, padded, grid, block_keys, count):
    """The seen bit off on the voxels of the box [a0, a1] x [b0, b1] x [c0, c1] (``words``:
    the states as uint64, 8 slots of a z row each): one block lookup per block the box meets
    (2 x 2 x 2 at most for a cube narrower than a block), one word per row and block."""
    local = (1 << bits) - 1
    a = a0
    while a <= a1:  # the box's part in one block along x, then the next block
        a_stop = min(a1, a | local)
        b = b0
        while b <= b1:
            b_stop = min(b1, b | local)
            c = c0
            while c <= c1:
                c_stop = min(c1, c | local)
                number = block_number(
                    a >> bits, b >> bits, c >> bits, dense, low, padded, grid, block_keys, count
                )
                z0, z1 = c & local, c_stop & local
                for x in range(a, a_stop + 1):
                    for y in range(b, b_stop + 1):
                        row = (
                            (number << (3 * bits))
                            | ((x & local) << (2 * bits))
                            | ((y & local) << bits)
                        ) >> 3  # its first word
                        for w in range(z0 >> 3, (z1 >> 3) + 1):  # one word at bits = 3
                            words[row + w] &= ~_seen_bytes(max(z0 - 8 * w, 0), min(z1 - 8 * w, 7))
                c = c_stop + 1
            b = b_stop + 1
        a = a_stop + 1


@kernel
def _clear_near(hit_keys, radius, words, bits, dense, low, padded, grid, block_keys, count):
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
        _clear_box(
            i - radius,
            i + radius,
            j - radius,
            j + radius,
            first - radius,
            last + radius,
            words,
            bits,
            dense,
            low,
            padded,
            grid,
            block_keys,
            count,
        )


@kernel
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
