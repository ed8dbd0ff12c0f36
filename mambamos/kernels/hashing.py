"""The voxel hash that the compiled hash tables share (the network's grid sample and neighbour
tables, the integrator's distinct keys): one slot expression for every table."""

from __future__ import annotations

import numpy as np

from mambamos.kernels import kernel

HASH = np.uint64(0x9E3779B97F4A7C15)  # Fibonacci hashing: odd, spreads neighbouring keys


@kernel
def hash_slot(key, bits):
    """The home slot of an int64 ``key`` in a table of ``2**bits`` slots (the top bits of
    key * HASH); collisions probe the next slots."""
    return np.int64((np.uint64(key) * HASH) >> np.uint64(64 - bits))


@kernel
def number_key(table, bits, keys, count, key):
    """The number of ``key`` in an open-addressing ``table`` of ``2**bits`` int32 slots (slot ->
    number, -1 empty; ``keys[number]`` its key), numbered ``count`` and inserted when new;
    returns (its number, the count after)."""
    mask = (1 << bits) - 1
    slot = hash_slot(key, bits)
    while True:
        number = table[slot]
        if number < 0:
            table[slot] = count
            keys[count] = key
            return np.int64(count), count + 1
        if keys[number] == key:
            return np.int64(number), count
        slot = (slot + 1) & mask


@kernel
def grown_table(table, keys, count):
    """``table`` with twice the slots, the ``count`` numbered keys inserted again; returns
    (the table, its bits). The caller grows it at half full: short probe runs."""
    bits = 1
    while (1 << bits) < 2 * table.shape[0]:
        bits += 1
    grown = np.full(1 << bits, -1, np.int32)
    mask = (1 << bits) - 1
    for number in range(count):
        slot = hash_slot(keys[number], bits)
        while grown[slot] >= 0:
            slot = (slot + 1) & mask
        grown[slot] = number
    return grown, bits
