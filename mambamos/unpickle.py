"""A restricted, tolerant unpickler for official Pointcept checkpoints.

Official ``model_best.pth`` files pickle the training scheduler (a ``pointcept`` class with a
bound method) next to the weights, so a plain ``torch.load(weights_only=True)`` refuses them and
``weights_only=False`` needs ``pointcept`` importable. This unpickler resolves only the globals
that tensors and containers need; every other global becomes an inert placeholder class, so
unknown modules load and nothing from the file is ever called.
"""

from __future__ import annotations

import collections
import logging
import pickle
import types

import torch

log = logging.getLogger(__name__)

_ALLOWED = {
    ("collections", "OrderedDict"): collections.OrderedDict,
    ("torch._utils", "_rebuild_tensor_v2"): torch._utils._rebuild_tensor_v2,
    ("torch._utils", "_rebuild_parameter"): torch._utils._rebuild_parameter,
    ("torch", "Size"): torch.Size,
    ("torch", "device"): torch.device,
}


class Placeholder:
    """Stands in for any object whose class is not allowed or cannot be imported."""

    source = "?"

    def __init__(self, *args, **kwargs):
        self.args, self.kwargs = args, kwargs

    def __setstate__(self, state):
        self.state = state

    def __repr__(self) -> str:
        return f"<placeholder for {self.source}>"


def _placeholder(module: str, name: str) -> type:
    return type(
        name, (Placeholder,), {"source": f"{module}.{name}", "__module__": "mambamos.unpickle"}
    )


class TolerantUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if (module, name) in _ALLOWED:
            return _ALLOWED[(module, name)]
        if module == "torch" and isinstance(getattr(torch, name, None), torch.dtype):
            return getattr(torch, name)
        log.debug("checkpoint global %s.%s replaced by a placeholder", module, name)
        return _placeholder(module, name)


def _load(file, **kwargs):
    return TolerantUnpickler(file, **kwargs).load()


# torch.load(pickle_module=...) wants an object with ``Unpickler`` and ``load``.
tolerant_pickle = types.SimpleNamespace(
    Unpickler=TolerantUnpickler, load=_load, __name__="tolerant_pickle"
)
