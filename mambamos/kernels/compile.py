"""Compile the kernels of a package ahead of time, for the argument types they have run with.

The caller runs a workload with the JIT first (``STATICMAP_KERNELS=jit``, set before any kernel
module is imported), so that every kernel the package's programs call has been compiled for
the types they pass; each of those versions becomes one function of the extension, compiled
for this CPU (numba.pycc, which needs a C compiler). Written into a temporary folder and moved
into place, the record last: a process never finds a half-written extension.
"""

from __future__ import annotations

import json
import logging
import shutil
import tempfile
from pathlib import Path

from mambamos.errors import MambaMOSError
from mambamos.kernels import defined, source_modules
from mambamos.kernels.extension import RECORD, folders, machine, source_hashes
from mambamos.kernels.types import any_layout_key, compiled_type, numba_key

logger = logging.getLogger(__name__)


def compiled_versions(package: str) -> dict[str, list[tuple[tuple, object]]]:
    """Per kernel of ``package`` that has run: (argument key, numba signature) of each version
    to compile: each that ran, in its layouts and in any layout."""
    versions = {}
    for name, dispatcher in defined(package).items():
        dispatcher = getattr(dispatcher, "jit", None) or dispatcher
        kept: dict[tuple, object] = {}
        for arguments in getattr(dispatcher, "signatures", []):
            result = dispatcher.overloads[arguments].signature.return_type
            key = tuple(numba_key(argument) for argument in arguments)
            for layouts_key, any_layout in ((key, False), (any_layout_key(key), True)):
                kept.setdefault(
                    layouts_key,
                    result(*(compiled_type(argument, any_layout) for argument in arguments)),
                )
        if kept:
            versions[name] = list(kept.items())
    return versions


def compile_package(package: str, folder: Path | None = None) -> Path:
    """The extension of ``package`` from the versions its kernels have run with; returns its
    folder (the first writable of ``extension.folders``, or ``folder``)."""
    from numba.pycc import CC

    if any(
        not hasattr(kernel, "signatures") and getattr(kernel, "jit", None) is None
        for kernel in defined(package).values()
    ):
        raise RuntimeError(
            f"{package}'s kernels run ahead-of-time code in this process: compile "
            "with STATICMAP_KERNELS=jit set before they are imported"
        )
    versions = compiled_versions(package)
    if not versions:
        raise RuntimeError(f"no kernel of {package} has run in this process")
    name = f"{package}_kernels"
    with tempfile.TemporaryDirectory(prefix=f"{name}-") as scratch:
        cc = _compiling(package, lambda: CC(name, source_module=__name__))  # checks for gcc
        cc.output_dir, cc.target_cpu, cc.verbose = scratch, "host", False
        exports = {kernel: [] for kernel in defined(package)}  # called by kernels only: []
        for kernel, kept in sorted(versions.items()):
            function = defined(package)[kernel]
            function = getattr(function, "py_func", None) or function
            for number, (key, signature) in enumerate(kept):
                symbol = f"{kernel.replace('.', '_')}_{number}"
                cc.export(symbol, signature)(function)
                exports[kernel].append([list(key), symbol])
        logger.info(
            "kernels: compiling %d versions of %d %s kernels ahead of time",
            sum(map(len, versions.values())),
            len(versions),
            package,
        )
        _compiling(package, cc.compile)
        built = Path(scratch) / cc.output_file
        target = _writable([folder] if folder else folders(package))
        record = {
            "package": package,
            "module": name,
            "file": built.name,
            "machine": machine(),
            "sources": source_hashes(source_modules()),
            "exports": exports,
        }
        (target / RECORD).unlink(missing_ok=True)  # no record: the old file is never read
        shutil.move(str(built), target / f".{built.name}.partial")
        (target / f".{built.name}.partial").replace(target / built.name)
        partial = target / f".{RECORD}.partial"
        partial.write_text(json.dumps(record, indent=1))
        partial.replace(target / RECORD)
    return target


def _compiling(package: str, step):
    """``step()``; a missing or failing C compiler as one clear error (numba.pycc raises a
    RuntimeError without one, setuptools' error classes, which vary by version, with one)."""
    try:
        return step()
    except Exception as error:  # noqa: BLE001 (see above: no common base class to name)
        raise MambaMOSError(
            f"compiling {package}'s kernels ahead of time failed "
            f"({type(error).__name__}: {error}); is a C compiler installed? "
            "Builds keep numba's JIT"
        ) from error


def _writable(candidates: list[Path]) -> Path:
    for folder in candidates:
        try:
            folder.mkdir(parents=True, exist_ok=True)
            probe = folder / ".write-probe"
            probe.write_text("")
            probe.unlink()
            return folder
        except OSError:
            continue
    raise OSError(f"no writable folder for compiled kernels among {candidates}")
