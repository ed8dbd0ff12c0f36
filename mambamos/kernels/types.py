"""Argument types as a key: what a call passes, and what an ahead-of-time signature takes.

numba picks a compiled version by its arguments' numba types; each of the extension's
functions takes one tuple of them. An array's key is its dtype, number of dimensions and
layout as numba reads it ('C' contiguous, 'F' Fortran order, 'A' any other), e.g. 'f4[2C]'; a
scalar's is its dtype (a Python int is int64, a float float64, a bool bool, as numba types
them). Each version is compiled twice: for the layouts it ran with (a strided 'A' loop was 1.6x
slower in the selective scan) and for any layout, so another layout still finds it.
"""

from __future__ import annotations

import numpy as np


def value_key(value) -> str | None:
    """'f4[2C]' for a C-ordered 2-d float32 array, 'i8' for an int, None for what no kernel
    takes."""
    if isinstance(value, np.ndarray):
        flags = value.flags
        layout = "C" if flags.c_contiguous else "F" if flags.f_contiguous else "A"
        return f"{value.dtype.str[1:]}[{value.ndim}{layout}]"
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


def any_layout_key(key: tuple) -> tuple:
    """The key of the any-layout version: every array's layout 'A'."""
    return tuple(part[:-2] + "A]" if part and part.endswith("]") else part for part in key)


def numba_key(numba_type) -> str:
    """``value_key`` of a value numba types as ``numba_type`` (an Array or a scalar type)."""
    numba_type = _unliteral(numba_type)
    if getattr(numba_type, "ndim", None) is not None and hasattr(numba_type, "layout"):
        return f"{np.dtype(str(numba_type.dtype)).str[1:]}[{numba_type.ndim}{numba_type.layout}]"
    return np.dtype(str(numba_type)).str[1:]


def compiled_type(numba_type, any_layout: bool = False):
    """A type as the extension compiles it: a literal as its type (a constant the JIT saw may
    be any value of it), an array writable, in any layout when ``any_layout``."""
    numba_type = _unliteral(numba_type)
    if getattr(numba_type, "ndim", None) is not None and hasattr(numba_type, "layout"):
        return numba_type.copy(layout="A" if any_layout else numba_type.layout, readonly=False)
    return numba_type


def _unliteral(numba_type):
    from numba.core.types import unliteral

    return unliteral(numba_type)
