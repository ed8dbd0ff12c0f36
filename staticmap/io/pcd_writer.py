"""A PCD v0.7 file written chunk by chunk (binary or ascii DATA), atomically.

The header holds the point count, so the count is given first; the rows follow in ``write``
calls (a streamed map: scan by scan) and the file is renamed into place only when all of them
came, as ``staticmap.io.ply.PlyWriter`` does for PLY. ``write_pcd`` writes through it.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from staticmap.io.counted_writer import CountedWriter
from staticmap.io.pcd_header import IDENTITY_VIEWPOINT, PcdHeader


def field_spec(name: str, dtype, count: int = 1) -> tuple[str, int, int]:
    """(TYPE, SIZE, COUNT) of a field of ``dtype`` (bool is stored as U 1)."""
    dtype = np.dtype(np.uint8 if np.dtype(dtype) == bool else dtype)
    kind = {"f": "F", "i": "I", "u": "U"}.get(dtype.kind)
    if kind is None:
        raise TypeError(f"PCD field {name!r}: cannot store dtype {dtype}")
    return kind, dtype.itemsize, int(count)


class PcdWriter(CountedWriter):
    """``count`` points of the fields ``specs`` ({name: (dtype, COUNT)}) written in chunks.

    ``viewpoint`` is ``tx ty tz qw qx qy qz`` (identity by default); ``data`` binary or ascii.
    A short or long file is an error and leaves nothing behind."""

    rows_are = "points"

    def __init__(
        self,
        path: str | Path,
        specs: dict[str, tuple],
        count: int,
        viewpoint: np.ndarray | None = None,
        data: str = "binary",
    ):
        if data not in ("binary", "ascii"):
            raise NotImplementedError(
                f"writing PCD DATA {data!r} is not supported (use binary or ascii)"
            )
        fields = {name: field_spec(name, *spec) for name, spec in specs.items()}
        kinds, sizes, counts = ([f[k] for f in fields.values()] for k in range(3))
        viewpoint = IDENTITY_VIEWPOINT if viewpoint is None else np.asarray(viewpoint, np.float64)
        self.header = PcdHeader(
            list(fields), sizes, kinds, counts, int(count), viewpoint.reshape(7), data
        )
        n = int(count)
        text = (
            "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
            f"FIELDS {' '.join(self.header.fields)}\nSIZE {' '.join(map(str, sizes))}\n"
            f"TYPE {' '.join(kinds)}\nCOUNT {' '.join(map(str, counts))}\n"
            f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT {' '.join(f'{v:.15g}' for v in self.header.viewpoint)}\n"
            f"POINTS {n}\nDATA {data}\n"
        )
        self._begin(path, n, text.encode("ascii"))

    def write(self, columns: dict[str, np.ndarray]) -> None:
        """Append points: one array per field ((N,) or (N, COUNT)), all of one length."""
        arrays = {name: np.asarray(columns[name]) for name in self.header.fields}
        lengths = {name: len(a) for name, a in arrays.items()}
        if len(set(lengths.values())) > 1:
            raise ValueError(f"PCD columns differ in length: {lengths}")
        n = next(iter(lengths.values()), 0)
        table = np.empty(n, dtype=self.header.dtype())
        for (name, column), count in zip(arrays.items(), self.header.counts):
            table[name] = column.reshape(n, count)
        if self.header.data == "binary":
            self._append(table.tobytes(), n)
        else:
            self._append(_ascii_body(table, self.header).encode("ascii"), n)


def _ascii_body(table: np.ndarray, header: PcdHeader) -> str:
    """Rows of text with enough digits to read every value back exactly."""
    formats = []
    for kind, size, count in zip(header.types, header.sizes, header.counts):
        formats += [("%.9g" if size == 4 else "%.17g") if kind == "F" else "%d"] * count
    buffer = io.StringIO()
    if len(table):
        flat = [table[name].reshape(len(table), -1).astype(np.float64) for name in header.fields]
        np.savetxt(buffer, np.hstack(flat), fmt=formats)
    return buffer.getvalue()
