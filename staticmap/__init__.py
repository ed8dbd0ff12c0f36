"""staticmap: clean static maps from LiDAR sequences.

The public Python API mirrors the CLI; heavy modules are imported on first use so that
``import staticmap`` stays cheap.
"""

from __future__ import annotations

__version__ = "0.1.0"

from staticmap.errors import DataError, StaticMapError
from staticmap.scan import Scan, Sequence

__all__ = ["DataError", "Scan", "Sequence", "StaticMapError", "__version__", "open_sequence"]


def open_sequence(path, sequence: str | None = None, **kwargs) -> Sequence:
    """Open a LiDAR sequence, choosing the reader from the path (see ``staticmap.datasets``)."""
    from staticmap.datasets import open_sequence as _open

    return _open(path, sequence=sequence, **kwargs)
