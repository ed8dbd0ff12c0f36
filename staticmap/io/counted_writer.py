"""A file whose header states its row count, written in chunks and renamed into place only
when exactly that many rows came (a short or long file is an error and leaves nothing).

``PlyWriter`` and ``PcdWriter`` are this with their own headers and row layouts.
"""

from __future__ import annotations

from pathlib import Path

from mambamos.files.atomic import atomic_open


class CountedWriter:
    """Subclasses call ``_begin`` in ``__init__`` and ``_append`` in their ``write``."""

    rows_are = "rows"  # what a row is called in the error message

    def _begin(self, path: str | Path, count: int, header: bytes) -> None:
        self.path, self.count, self.written = Path(path), int(count), 0
        self._header, self._opened = header, None

    def __enter__(self):
        self._opened = atomic_open(self.path, "wb")
        self._handle = self._opened.__enter__()
        self._handle.write(self._header)
        return self

    def _append(self, data: bytes, rows: int) -> None:
        self._handle.write(data)
        self.written += rows

    def __exit__(self, kind, error, traceback) -> bool:
        if kind is None and self.written != self.count:
            mismatch = ValueError(
                f"{self.path}: {self.written} {self.rows_are} written, the header says {self.count}"
            )
            self._opened.__exit__(ValueError, mismatch, None)  # removes the temporary file
            raise mismatch
        return self._opened.__exit__(kind, error, traceback)  # renames only without an error
