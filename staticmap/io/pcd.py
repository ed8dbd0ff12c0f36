"""PCD v0.7 files in numpy: header (FIELDS/SIZE/TYPE/COUNT, VIEWPOINT), DATA ascii, binary
and binary_compressed (LZF) on reading; ascii and binary on writing.

``read_pcd`` returns the columns by field name (shape (N,) for COUNT 1, (N, COUNT) otherwise)
and the VIEWPOINT ``tx ty tz qw qx qy qz``. Problems raise ``DataError`` naming the file.
"""

from __future__ import annotations

import io
from pathlib import Path

import numpy as np

from staticmap.atomic import atomic_open
from staticmap.errors import DataError
from staticmap.io.lzf import lzf_decompress
from staticmap.io.pcd_header import IDENTITY_VIEWPOINT, PcdHeader, parse_header
from staticmap.io.reading import read_bytes


def _decode(path: Path, header: PcdHeader, body: bytes, frame: int | None) -> np.ndarray:
    dtype, n = header.dtype(), header.points
    if header.data == "binary":
        if len(body) < n * dtype.itemsize:
            raise DataError(
                path,
                f"truncated PCD data: {len(body)} bytes for {n} points of {dtype.itemsize} bytes",
                frame,
            )
        if len(body) >= (n + 1) * dtype.itemsize:  # a stray byte or newline is tolerated
            raise DataError(
                path,
                f"POINTS {n} but the data holds {len(body) // dtype.itemsize} points: the header "
                "would hide the rest",
                frame,
            )
        return np.frombuffer(body, dtype=dtype, count=n)
    if header.data == "ascii":
        try:
            values = np.asarray(body.decode("ascii").split(), dtype=np.float64)
        except (UnicodeDecodeError, ValueError) as error:
            raise DataError(path, f"unreadable ascii PCD data ({error})", frame) from None
        width = sum(header.counts)
        if len(values) != n * width:
            raise DataError(
                path, f"truncated PCD data: {len(values)} values for {n} points of {width}", frame
            )
        table = values.reshape(n, width)
        out = np.empty(n, dtype=dtype)
        column = 0
        for name, count in zip(header.fields, header.counts):
            out[name] = table[:, column : column + count]
            column += count
        return out
    if header.data == "binary_compressed":
        if len(body) < 8:
            raise DataError(path, "truncated PCD data: no compressed-size words", frame)
        packed, size = np.frombuffer(body[:8], dtype="<u4")
        try:
            plain = lzf_decompress(body[8 : 8 + int(packed)], int(size))
        except ValueError as error:
            raise DataError(path, f"corrupt binary_compressed PCD data ({error})", frame) from None
        if int(size) != n * dtype.itemsize:
            raise DataError(
                path,
                f"binary_compressed PCD holds {size} bytes, {n} points need {n * dtype.itemsize}",
                frame,
            )
        out, offset = np.empty(n, dtype=dtype), 0
        for name in header.fields:  # the columns are stored one after the other
            column_dtype = dtype[name]
            out[name] = np.frombuffer(plain, dtype=column_dtype, count=n, offset=offset)
            offset += n * column_dtype.itemsize
        return out
    raise DataError(
        path,
        f"unsupported PCD DATA {header.data!r} (expected ascii, binary or binary_compressed)",
        frame,
    )


def read_pcd(
    path: str | Path, frame: int | None = None, fields: tuple[str, ...] | None = None
) -> tuple[dict[str, np.ndarray], np.ndarray]:
    """Read a PCD file: ({field: column}, viewpoint (7,) ``tx ty tz qw qx qy qz``).

    ``fields`` restricts the columns that are extracted (all by default); a missing one raises.
    """
    path = Path(path)
    raw = read_bytes(path, "PCD", frame)
    header, offset = parse_header(path, raw, frame)
    wanted = header.fields if fields is None else list(fields)
    missing = [name for name in wanted if name not in header.fields]
    if missing:
        raise DataError(
            path, f"PCD has no {', '.join(missing)} field (FIELDS {' '.join(header.fields)})", frame
        )
    table = _decode(path, header, raw[offset:], frame)
    columns = {}
    for name in wanted:
        column = np.ascontiguousarray(table[name])
        columns[name] = column.reshape(-1) if column.shape[1:] == (1,) else column
    return columns, header.viewpoint


def _type_of(name: str, column: np.ndarray) -> tuple[str, int, int]:
    kind = {"f": "F", "i": "I", "u": "U", "b": "U"}.get(column.dtype.kind)
    if kind is None:
        raise TypeError(f"PCD field {name!r}: cannot store dtype {column.dtype}")
    return kind, column.dtype.itemsize, 1 if column.ndim == 1 else column.shape[1]


def write_pcd(
    path: str | Path,
    columns: dict[str, np.ndarray],
    viewpoint: np.ndarray | None = None,
    data: str = "binary",
) -> None:
    """Write columns (each (N,) or (N, COUNT)) as a PCD v0.7 file, atomically.

    ``viewpoint`` is ``tx ty tz qw qx qy qz`` (identity by default); ``data`` is binary or ascii.
    """
    arrays = {name: np.asarray(c) for name, c in columns.items()}
    arrays = {name: a.astype(np.uint8) if a.dtype == bool else a for name, a in arrays.items()}
    n = len(next(iter(arrays.values()))) if arrays else 0
    if any(len(a) != n for a in arrays.values()):
        lengths = {name: len(a) for name, a in arrays.items()}
        raise ValueError(f"PCD columns differ in length: {lengths}")
    specs = [_type_of(name, a) for name, a in arrays.items()]
    kinds, sizes, counts = ([spec[k] for spec in specs] for k in range(3))
    viewpoint = IDENTITY_VIEWPOINT if viewpoint is None else np.asarray(viewpoint, np.float64)
    header = PcdHeader(list(arrays), sizes, kinds, counts, n, viewpoint.reshape(7), data)
    table = np.empty(n, dtype=header.dtype())
    for (name, column), count in zip(arrays.items(), counts):
        table[name] = column.reshape(n, count)
    text = (
        "# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
        f"FIELDS {' '.join(header.fields)}\nSIZE {' '.join(map(str, sizes))}\n"
        f"TYPE {' '.join(kinds)}\nCOUNT {' '.join(map(str, counts))}\n"
        f"WIDTH {n}\nHEIGHT 1\nVIEWPOINT {' '.join(f'{v:.15g}' for v in header.viewpoint)}\n"
        f"POINTS {n}\nDATA {data}\n"
    )
    if data == "binary":
        body = table.tobytes()
    elif data == "ascii":
        body = _ascii_body(table, header).encode("ascii")
    else:
        raise NotImplementedError(
            f"writing PCD DATA {data!r} is not supported (use binary or ascii)"
        )
    with atomic_open(path, "wb") as handle:
        handle.write(text.encode("ascii") + body)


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
