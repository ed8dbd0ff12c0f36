"""The voxel hash that the compiled hash tables share (the network's grid sample and neighbour
tables, the integrator's distinct keys): one slot expression for every table."""

from __future__ import annotations

import numpy as np

from staticmap.kernels import kernel

HASH = np.uint64(0x9E3779B97F4A7C15)  # Fibonacci hashing: odd, spreads neighbouring keys


@kernel
def hash_slot(key, bits):
    """The home slot of an int64 ``key`` in a table of ``2**bits`` slots (the top bits of
    key * HASH); collisions probe the next slots."""
    return np.int64((np.uint64(key) * HASH) >> np.uint64(64 - bits))
