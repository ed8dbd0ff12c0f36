"""What the benchmark scripts share: the machine line every printed table starts with, and the
resident memory now (the peak is the library's ``staticmap.pipeline.report.peak_memory_mb``)."""

from __future__ import annotations

import os
import platform
from pathlib import Path


def machine() -> str:
    """CPU model, cores, Python and the load at the start (timings are only comparable within
    one run: the machine may be shared)."""
    model = platform.processor() or platform.machine()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        names = [
            line.split(":", 1)[1].strip()
            for line in cpuinfo.read_text().splitlines()
            if line.startswith("model name")
        ]
        model = names[0] if names else model
    load = f", load {os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else ""
    return f"{model}, {os.cpu_count()} cores{load}, Python {platform.python_version()}"


def resident_mb() -> float:
    """This process's resident memory now, in MB (Linux)."""
    with open("/proc/self/statm") as handle:
        return int(handle.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def tree_resident_mb() -> float:
    """Resident memory of this process and its child processes (the online mapper's sensor and
    network processes), in MB (Linux: /proc's children lists)."""
    total, todo = 0.0, [os.getpid()]
    page = os.sysconf("SC_PAGE_SIZE") / 2**20
    while todo:
        pid = todo.pop()
        try:
            with open(f"/proc/{pid}/statm") as handle:
                total += int(handle.read().split()[1]) * page
            for task in os.listdir(f"/proc/{pid}/task"):
                with open(f"/proc/{pid}/task/{task}/children") as handle:
                    todo.extend(int(child) for child in handle.read().split())
        except (FileNotFoundError, ProcessLookupError, PermissionError):
            continue  # a child that ended meanwhile
    return total


def tree_environment(tree: Path, threads: int) -> dict[str, str]:
    """This environment with ``PYTHONPATH`` on a source ``tree`` and ``OMP_NUM_THREADS`` set to
    ``threads`` (OpenBLAS reads it too); 0 leaves the thread variables unset, as a plain
    ``staticmap build`` runs, where OpenBLAS starts one thread a core."""
    env = dict(os.environ, PYTHONPATH=str(tree))
    for name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env.pop(name, None)
    if threads:
        env["OMP_NUM_THREADS"] = str(threads)
    return env
