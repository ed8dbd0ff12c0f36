"""One BLAS thread where staticmap's own threads and processes already fill the cores.

numpy's OpenBLAS starts a thread per core and lets it spin after each product; beside a second
process or a torch thread on a 2-core machine that spinning takes the other core's time
(0.10-0.25 CPU s a window in the build's worker; 0.09 CPU s a scan in the online mapper, whose
per-scan products are small). ``one_blas_thread_env`` is for a child about to be spawned (it
reads the variables when it imports numpy); ``OneBlasThread`` limits this process's BLAS while
a block runs (threadpoolctl: the library's own call, restored after), for code that runs in a
user's process, where numpy was imported long before.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager

BLAS_THREADS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


@contextmanager
def one_blas_thread_env() -> Iterator[None]:
    """The BLAS variables at 1 while a child is spawned, unless the user set them."""
    names = [name for name in BLAS_THREADS if name not in os.environ]
    os.environ.update(dict.fromkeys(names, "1"))
    try:
        yield
    finally:
        for name in names:
            os.environ.pop(name, None)


class OneBlasThread:
    """``with limiter:``: this process's BLAS on one thread inside the block (27 us a use)."""

    def __init__(self):
        from threadpoolctl import ThreadpoolController

        self._controller = ThreadpoolController()
        self._limit = None

    def __enter__(self) -> OneBlasThread:
        self._limit = self._controller.limit(limits=1, user_api="blas")
        return self

    def __exit__(self, *exc) -> None:
        limit, self._limit = self._limit, None
        if limit is not None:
            limit.restore_original_limits()
