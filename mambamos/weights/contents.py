"""What a checkpoint holds, checked for types, with or without torch.

``peek(path)`` reads a ``torch.save`` zip archive's pickle without torch and without running
anything from it: tensors become :class:`TensorMark`, every other class an inert placeholder,
so a build can check ``--weights`` in a few milliseconds before any work. ``check_ours`` is
the one type check of our format's entries, used by that peek and by the real load.
"""

from __future__ import annotations

import collections
import io
import pickle
import zipfile
from pathlib import Path
from typing import Callable

from mambamos.presets import ModelConfig


class TensorMark:
    """A tensor in a peeked checkpoint (its data is never read)."""

    def __init__(self, *args, **kwargs):
        pass


class _Inert:
    """Any other class named in the pickle: built from nothing, never called."""

    def __init__(self, *args, **kwargs):
        pass

    def __setstate__(self, state):
        pass


class _PeekUnpickler(pickle.Unpickler):
    def find_class(self, module: str, name: str):
        if (module, name) == ("collections", "OrderedDict"):
            return collections.OrderedDict
        if module.startswith("torch") and "rebuild" in name:
            return TensorMark
        return type(f"{module}.{name}", (_Inert,), {})

    def persistent_load(self, pid):  # tensor storages live outside the pickle
        return None


def peek(path: Path, limit: int = 64 << 20) -> object | None:
    """The unpickled object tree of a ``torch.save`` zip archive (None for a legacy pickle,
    which keeps its tensors inside the stream)."""
    if not zipfile.is_zipfile(path):
        return None
    with zipfile.ZipFile(path) as archive:
        names = [info for info in archive.infolist() if info.filename.endswith("/data.pkl")]
        if len(names) != 1 or names[0].file_size > limit:
            raise ValueError("no single data.pkl of a reasonable size in the archive")
        data = archive.read(names[0])
    return _PeekUnpickler(io.BytesIO(data)).load()


def check_ours(raw: dict, is_tensor: Callable[[object], bool]) -> str | None:
    """The problem with one of our checkpoints' entries (``config``, ``state_dict``), or None."""
    saved_config, state = raw.get("config"), raw.get("state_dict")
    if not isinstance(saved_config, dict):
        return f"checkpoint entry 'config' is {_kind(saved_config)}, not a mapping of settings"
    if not isinstance(state, dict) or not state:
        return "checkpoint entry 'state_dict' is not a mapping of tensors"
    for key, value in state.items():
        if not isinstance(key, str) or not is_tensor(value):
            return f"state_dict entry {key!r} is not a tensor"
    defaults = ModelConfig()
    for key, value in saved_config.items():
        if key in ModelConfig.__dataclass_fields__ and not _same_kind(
            getattr(defaults, key), value
        ):
            return (
                f"checkpoint config entry {key!r} is {_kind(value)}, not "
                f"{type(getattr(defaults, key)).__name__}"
            )
    return None


def _kind(value: object) -> str:
    return (
        f"an object of {type(value).__name__}"
        if isinstance(value, _Inert)
        else type(value).__name__
    )


def _same_kind(default: object, value: object) -> bool:
    """Whether a saved setting has the type of the field's default (an int may be a float)."""
    if default is None:
        return True
    if isinstance(default, bool) or isinstance(value, bool):
        return isinstance(value, bool) and isinstance(default, bool)
    if isinstance(default, (tuple, list)):
        return isinstance(value, (tuple, list)) and all(
            isinstance(item, (int, float, str)) and not isinstance(item, bool) for item in value
        )
    if isinstance(default, float):
        return isinstance(value, (int, float))
    return isinstance(value, type(default))
