"""Freed heap memory back to the system (glibc), after large arrays of varying sizes are freed.

glibc serves an allocation below its mmap threshold from the heap, and the threshold rises to
the size of each mmapped block freed (up to 32 MB): after a few rounds of freeing windows and
tensors most arrays come from the heap, whose freed pages stay in the process until trimmed.
"""

from __future__ import annotations

import ctypes
import logging

logger = logging.getLogger(__name__)


def trim_heap() -> None:
    """``malloc_trim(0)``: every arena's free pages back to the system (a no-op off glibc)."""
    try:
        ctypes.CDLL("libc.so.6").malloc_trim(0)
    except (OSError, AttributeError):  # not glibc
        logger.debug("no malloc_trim: not glibc")
