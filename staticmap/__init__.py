"""staticmap: clean static maps from LiDAR sequences.

The public Python API mirrors the CLI; heavy modules are imported on first use so that
``import staticmap`` stays cheap.
"""

from __future__ import annotations

__version__ = "0.1.0"

from staticmap.errors import DataError, StaticMapError
from staticmap.scan import Scan, Sequence

__all__ = [
    "BuildConfig",
    "DataError",
    "OnlineConfig",
    "OnlineMapper",
    "PosesConfig",
    "Scan",
    "Sequence",
    "StaticMapError",
    "__version__",
    "build_static_map",
    "estimate_poses",
    "open_sequence",
]

# name -> module, imported on first access (PEP 562)
_LAZY = {
    "build_static_map": "staticmap.pipeline.build",
    "BuildConfig": "staticmap.pipeline.config",
    "estimate_poses": "staticmap.poses.pipeline",
    "OnlineConfig": "staticmap.pipeline.online_config",
    "OnlineMapper": "staticmap.pipeline.online",
    "PosesConfig": "staticmap.poses.pipeline",
}


def __getattr__(name: str):
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'staticmap' has no attribute {name!r}")


def open_sequence(path, sequence: str | None = None, **kwargs) -> Sequence:
    """Open a LiDAR sequence, choosing the reader from the path (see ``staticmap.datasets``)."""
    from staticmap.datasets import open_sequence as _open

    return _open(path, sequence=sequence, **kwargs)
