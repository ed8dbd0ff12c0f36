"""PCD v0.7 files in numpy: header (FIELDS/SIZE/TYPE/COUNT, VIEWPOINT), DATA ascii, binary
and binary_compressed (LZF) on reading; ascii and binary on writing (``PcdWriter``:
chunk by chunk).

``read_pcd`` returns the columns by field name (shape (N,) for COUNT 1, (N, COUNT) otherwise)
and the VIEWPOINT ``tx ty tz qw qx qy qz``. Problems raise ``DataError`` naming the file.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.files.reading import read_bytes
from staticmap.errors import DataError
from staticmap.io.lzf import lzf_decompress
from staticmap.io.pcd_header import PcdHeader, parse_header
from staticmap.io.pcd_writer import PcdWriter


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
    n = len(next(iter(arrays.values()))) if arrays else 0
    if any(len(a) != n for a in arrays.values()):
        lengths = {name: len(a) for name, a in arrays.items()}
        raise ValueError(f"PCD columns differ in length: {lengths}")
    specs = {name: (a.dtype, 1 if a.ndim == 1 else a.shape[1]) for name, a in arrays.items()}
    with PcdWriter(path, specs, n, viewpoint, data) as writer:
        writer.write(arrays)
