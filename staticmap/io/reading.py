"""The one way a format reader opens its file: all the bytes, or a ``DataError`` naming it."""

from __future__ import annotations

from pathlib import Path

from staticmap.errors import DataError


def read_bytes(path: str | Path, what: str, frame: int | None = None) -> bytes:
    """The file's bytes; an unreadable file raises ``DataError`` ("cannot read {what} (...)")."""
    try:
        return Path(path).read_bytes()
    except OSError as error:
        raise DataError(path, f"cannot read {what} ({error.strerror})", frame) from error
