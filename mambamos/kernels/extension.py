"""Where a package's ahead-of-time kernels are, and whether they are fresh.

Beside the extension module lies ``kernels.json``: the machine it was compiled for (Python,
architecture, CPU flags: it is compiled for this CPU), a hash of every kernel module's source
and the extension's function for each kernel and argument types. An extension whose record
differs in anything from this process's is not used (the JIT is, with a debug message).
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.machinery
import importlib.util
import json
import logging
import os
import platform
import sys
from pathlib import Path

logger = logging.getLogger(__name__)

RECORD = "kernels.json"


def folders(package: str) -> list[Path]:
    """Where the extension of ``package`` is written and looked for: inside the package (an
    editable or user install), else the user's cache."""
    inside = package_folder(package) / "_compiled"
    cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return [inside, cache / "staticmap" / "kernels" / package]


def package_folder(package: str) -> Path:
    module = sys.modules.get(package) or importlib.import_module(package)  # being imported
    return Path(module.__file__).parent


def machine() -> dict[str, str]:
    """What the extension must have been compiled for."""
    flags = platform.processor()
    try:
        with open("/proc/cpuinfo") as handle:
            flags = next((line for line in handle if line.startswith("flags")), flags)
    except OSError:
        pass
    return {
        "python": sys.version,
        "machine": platform.machine(),
        "cpu": hashlib.sha256(flags.encode()).hexdigest()[:16],
    }


def source_hashes(modules: list[str]) -> dict[str, str]:
    """sha256 of the source file of each module (dotted names; a kernel may call kernels of
    the other package, so both packages' kernel modules are in each record)."""
    hashes = {}
    for module in modules:
        top, _, rest = module.partition(".")
        path = package_folder(top) / Path(*rest.split(".")).with_suffix(".py")
        try:
            hashes[module] = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:
            hashes[module] = "missing"
    return hashes


class Extension:
    """A loaded extension: its functions for each kernel, by argument types."""

    def __init__(self, module, exports: dict[str, list]):
        self._module, self._exports = module, exports

    def functions(self, kernel: str) -> dict[tuple, object] | None:
        """The compiled functions of ``kernel`` by argument key (none for a kernel that only
        other kernels call); None for a kernel the extension does not know."""
        exports = self._exports.get(kernel)
        if exports is None:
            return None
        return {tuple(key): getattr(self._module, symbol) for key, symbol in exports}


def find_extension(package: str) -> Extension | None:
    for folder in folders(package):
        record_path = folder / RECORD
        if not record_path.is_file():
            continue
        try:
            record = json.loads(record_path.read_text())
            stale = _stale(package, record)
            if stale:
                logger.debug("kernels: %s is stale (%s); numba's JIT", folder, stale)
                continue
            return Extension(_load(record["module"], folder / record["file"]), record["exports"])
        except (OSError, ValueError, KeyError, ImportError) as error:
            logger.debug("kernels: %s not usable (%s); numba's JIT", folder, error)
    return None


def _stale(package: str, record: dict) -> str | None:
    if record.get("machine") != machine():
        return "compiled for another machine or Python"
    if record.get("sources") != source_hashes(list(record.get("sources", {}))):
        return "a kernel module changed since"
    return None


def _load(name: str, path: Path):
    loader = importlib.machinery.ExtensionFileLoader(name, str(path))
    spec = importlib.util.spec_from_file_location(name, path, loader=loader)
    module = importlib.util.module_from_spec(spec)
    loader.exec_module(module)
    return module
