"""Compiled loops: numba's JIT, or the same functions compiled ahead of time.

A kernel is written once, for numba, with ``@kernel`` (numba's ``njit(cache=True, nogil=True)``).
A process that runs JIT kernels pays numba's fixed costs before its first one: importing numba
(0.4-0.6 CPU s), its typing and lowering registries with the BLAS check that imports
scipy.linalg (0.6-1.1 s), loading each cached kernel; a build pays them twice, in the build's
process and in the labeler's. ``staticmap compile-kernels`` (``mambamos.kernels.compile``)
compiles a package's kernels ahead of time (numba.pycc) into one extension module beside the
package; a process that finds it fresh (the same kernel sources, Python, machine and CPU)
calls those functions and never imports numba.

A call with argument types that were not compiled ahead of time (another dtype: training, a
test) switches the package to the JIT for the rest of the process: the same results, numba's
costs. ``STATICMAP_KERNELS=jit`` always uses the JIT (while editing a kernel, say).
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable

from mambamos.kernels.extension import Extension, find_extension
from mambamos.kernels.types import any_layout_key, call_key

logger = logging.getLogger(__name__)

__all__ = ["intrinsic", "kernel", "Kernel", "mode"]


class Kernel:
    """A kernel of a package whose extension is loaded: its compiled functions by argument
    types, and numba's dispatcher once the package has switched to the JIT."""

    def __init__(self, function: Callable, package: _Package, compiled: dict):
        self.py_func = function
        self.name = f"{function.__module__}.{function.__name__}"
        self._package = package
        self._compiled = compiled  # call_key -> the extension's function
        self.jit = None  # numba's dispatcher, once the package uses the JIT
        self.__doc__, self.__name__ = function.__doc__, function.__name__

    def __call__(self, *args, **keywords):
        if keywords:  # the extension's functions take positions only
            import inspect

            args = inspect.signature(self.py_func).bind(*args, **keywords).args
        if self.jit is None:
            key = call_key(args)
            compiled = self._compiled.get(key) or self._compiled.get(any_layout_key(key))
            if compiled is not None:
                return compiled(*args)
            logger.debug(
                "kernels: %s%s was not compiled ahead of time; numba's JIT from now on",
                self.name,
                call_key(args),
            )
            use_jit_everywhere()
        return self.jit(*args)


class Intrinsic:
    """A helper of kernels written in LLVM IR (``numba.extending.intrinsic``). While the
    extension is used it is a placeholder: only kernels call it, and the extension holds them
    compiled; numba's intrinsic is made when the package switches to the JIT."""

    def __init__(self, function: Callable):
        self.py_func = function
        self.numba = None
        self.__doc__, self.__name__ = function.__doc__, function.__name__

    def __call__(self, *args):
        raise TypeError(f"{self.__name__} is an intrinsic: only kernels call it")


class _Package:
    """The kernels of one top-level package (``mambamos``, ``staticmap``) and how they run."""

    def __init__(self, name: str):
        self.name = name
        self.kernels: list[Kernel] = []  # those the extension holds, while it is used
        self.defined: dict[str, object] = {}  # every kernel: name -> what ``kernel`` returned
        self.intrinsics: list[Intrinsic] = []  # placeholders, while the extension is used
        self.intrinsic_modules: set[str] = set()
        self.extension: Extension | None = None
        self.jit = _JIT_EVERYWHERE or os.environ.get("STATICMAP_KERNELS", "").lower() == "jit"
        if not self.jit:
            self.extension = find_extension(name)
            if self.extension is None:  # the JIT here: then everywhere (kernels call across)
                use_jit_everywhere()
                self.jit = True

    def wrap(self, function: Callable):
        name = f"{function.__module__}.{function.__name__}"
        self.defined[name] = wrapped = self._wrap(function)
        return wrapped

    def _wrap(self, function: Callable):
        if not self.jit:
            compiled = self.extension.functions(f"{function.__module__}.{function.__name__}")
            if compiled is not None:
                wrapped = Kernel(function, self, compiled)
                self.kernels.append(wrapped)
                return wrapped
            logger.debug(
                "kernels: %s.%s is not in %s's extension (compiled before it was "
                "written?); numba's JIT",
                function.__module__,
                function.__name__,
                self.name,
            )
            use_jit_everywhere()
        return _njit(function)


def _njit(function: Callable):
    from numba import njit

    return njit(cache=True, nogil=True)(function)


_PACKAGES: dict[str, _Package] = {}
_JIT_EVERYWHERE = False


def use_jit_everywhere() -> None:
    """numba's JIT for every kernel of every package from now on (and numba's intrinsics),
    in the modules' globals too: a JIT kernel calls the others through its module's globals,
    the other package's among them (the voxel hash), which must all be numba's then."""
    import sys

    from numba.extending import intrinsic as numba_intrinsic

    global _JIT_EVERYWHERE
    _JIT_EVERYWHERE = True
    for package in _PACKAGES.values():
        package.jit = True
        for wrapped in package.kernels:
            if wrapped.jit is None:
                wrapped.jit = _njit(wrapped.py_func)
        for placeholder in package.intrinsics:
            if placeholder.numba is None:
                placeholder.numba = numba_intrinsic(placeholder.py_func)
    # Every module of the packages, those being imported included (one that imported a
    # kernel of the other package before defining its own): a few hundred dicts, once.
    modules = [
        module
        for name, module in list(sys.modules.items())
        if name.partition(".")[0] in _PACKAGES and module is not None
    ]
    for module in modules:
        for attribute, value in list(vars(module).items()):
            if isinstance(value, Kernel):
                setattr(module, attribute, value.jit)
            elif isinstance(value, Intrinsic):
                setattr(module, attribute, value.numba)


def _package(module: str) -> _Package:
    name = module.partition(".")[0]
    if name not in _PACKAGES:
        _PACKAGES[name] = _Package(name)
    return _PACKAGES[name]


def kernel(function: Callable):
    """``numba.njit(cache=True, nogil=True)``, or the function compiled ahead of time."""
    return _package(function.__module__).wrap(function)


def intrinsic(function: Callable):
    """``numba.extending.intrinsic``, or its placeholder while the extension is used. A kernel
    module that calls one imports it from its module as a global (``from m import fma``)."""
    package = _package(function.__module__)
    package.intrinsic_modules.add(function.__module__)
    if package.jit:
        from numba.extending import intrinsic as numba_intrinsic

        return numba_intrinsic(function)
    placeholder = Intrinsic(function)
    package.intrinsics.append(placeholder)
    return placeholder


def mode(package: str) -> str:
    """How ``package``'s kernels run in this process: "aot" or "jit"."""
    return "jit" if _package(package).jit else "aot"


def source_modules() -> list[str]:
    """The modules of every kernel and intrinsic imported so far, of both packages: what the
    compiled kernels come from (a kernel may call another package's)."""
    names = set()
    for package in _PACKAGES.values():
        names |= {name.rpartition(".")[0] for name in package.defined} | package.intrinsic_modules
    return sorted(names)


def defined(package: str) -> dict[str, object]:
    """Every kernel of ``package`` imported so far: its name, and ``Kernel`` or numba's
    dispatcher."""
    return dict(_package(package).defined)
