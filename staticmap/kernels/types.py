"""Argument types as a key: what a call passes, and what an ahead-of-time signature takes.

numba picks a compiled version by its arguments' numba types; the extension's functions each
take one tuple of them. Arrays are compiled for any layout ('A'), so a key holds an array's
dtype and number of dimensions; a scalar's key is its dtype (a Python int is int64, a float
float64, a bool bool, as numba types them).
"""

from __future__ import annotations

import numpy as np


def value_key(value) -> str | None:
    """'f4[2]' for a 2-d float32 array, 'i8' for an int, None for what no kernel takes."""
    if isinstance(value, np.ndarray):
        return f"{value.dtype.str[1:]}[{value.ndim}]"
    if isinstance(value, (bool, np.bool_)):
        return "b1"
    if isinstance(value, np.generic):
        return value.dtype.str[1:]
    if isinstance(value, int):
        return "i8"
    if isinstance(value, float):
        return "f8"
    return None


def call_key(args: tuple) -> tuple:
    return tuple(value_key(value) for value in args)


def numba_key(numba_type) -> str:
    """``value_key`` of a value numba types as ``numba_type`` (an Array or a scalar type)."""
    numba_type = _unliteral(numba_type)
    dtype = getattr(numba_type, "dtype", None)
    if getattr(numba_type, "ndim", None) is not None and dtype is not None:
        return f"{np.dtype(str(dtype)).str[1:]}[{numba_type.ndim}]"
    return np.dtype(str(numba_type)).str[1:]


def any_layout(numba_type):
    """An array type as the extension compiles it: any layout, writable (a literal as its
    type: a constant the JIT saw may be any value of it)."""
    numba_type = _unliteral(numba_type)
    if getattr(numba_type, "ndim", None) is not None and hasattr(numba_type, "layout"):
        return numba_type.copy(layout="A", readonly=False)
    return numba_type


def _unliteral(numba_type):
    from numba.core.types import unliteral

    return unliteral(numba_type)
