"""PLY point clouds in numpy: the ``vertex`` element of ascii, binary_little_endian and
binary_big_endian files on reading; binary_little_endian on writing.

Why not open3d: its tensor PLY writer (0.20) cannot store UInt32 (our ``label`` field) and
refuses empty clouds, and its reader returns an empty cloud for an unreadable file instead of
failing. This module keeps every column's dtype exactly.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.files.reading import open_regular, read_bytes
from staticmap.errors import DataError
from staticmap.io.counted_writer import CountedWriter

# PLY scalar type names (both spellings) and the numpy codes they stand for.
_ALIASES = {
    "i1": ("char", "int8"),
    "u1": ("uchar", "uint8"),
    "i2": ("short", "int16"),
    "u2": ("ushort", "uint16"),
    "i4": ("int", "int32"),
    "u4": ("uint", "uint32"),
    "f4": ("float", "float32"),
    "f8": ("double", "float64"),
}
_TYPES = {name: code for code, names in _ALIASES.items() for name in names}
_NAMES = {code: names[0] for code, names in _ALIASES.items()}
_FORMATS = {"ascii": None, "binary_little_endian": "<", "binary_big_endian": ">"}


def _parse_header(path: Path, raw: bytes, frame: int | None) -> tuple[str, list, int]:
    end = raw.find(b"end_header")
    if not raw.startswith(b"ply") or end < 0:
        raise DataError(path, "not a PLY file (no 'ply' magic or no end_header)", frame)
    start = raw.find(b"\n", end) + 1
    fmt, elements = None, []  # elements: [name, count, [(property, type)]]
    for line in raw[:end].decode("ascii", "replace").splitlines()[1:]:
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "format" and len(words) >= 2 and words[1] in _FORMATS:
            fmt = words[1]
        elif words[0] == "element" and len(words) == 3 and words[2].isdigit():
            elements.append([words[1], int(words[2]), []])
        elif words[0] == "property" and elements and len(words) == 3 and words[1] in _TYPES:
            elements[-1][2].append((words[2], _TYPES[words[1]]))
        elif words[0] == "property" and elements and words[1:2] == ["list"]:
            elements[-1][2].append((words[-1], "list"))
        else:
            raise DataError(path, f"unreadable PLY header line {line.strip()!r}", frame)
    if fmt is None:
        raise DataError(path, "unreadable PLY header: no supported format line", frame)
    return fmt, elements, start


def read_ply(path: str | Path, frame: int | None = None) -> dict[str, np.ndarray]:
    """The columns of the ``vertex`` element by property name, in their stored dtypes."""
    path = Path(path)
    raw = read_bytes(path, "PLY", frame)
    fmt, elements, offset = _parse_header(path, raw, frame)
    order = _FORMATS[fmt]
    lines = raw[offset:].decode("ascii", "replace").splitlines() if order is None else None
    for name, count, properties in elements:
        if name != "vertex" and any(t == "list" for _, t in properties):
            raise DataError(
                path, f"PLY element {name!r} with list properties precedes the vertices", frame
            )
        if order is None:
            rows, lines = lines[:count], lines[count:]
        if name != "vertex":
            offset += count * sum(np.dtype(t).itemsize for _, t in properties)
            continue
        if any(t == "list" for _, t in properties):
            raise DataError(path, "PLY vertex element with a list property is not supported", frame)
        dtype = np.dtype([(p, order + t if order else t) for p, t in properties])
        if order is None:
            try:
                table = np.asarray(" ".join(rows).split(), dtype=np.float64)
                table = table.reshape(count, len(properties))
            except ValueError:
                raise DataError(
                    path, f"truncated or unreadable ascii PLY data ({count} vertices)", frame
                ) from None
            return {p: table[:, k].astype(t) for k, (p, t) in enumerate(properties)}
        if len(raw) - offset < count * dtype.itemsize:
            raise DataError(
                path,
                f"truncated PLY data: {count} vertices need {count * dtype.itemsize} bytes",
                frame,
            )
        table = np.frombuffer(raw, dtype=dtype, count=count, offset=offset)
        return {p: table[p].astype(t) for p, t in properties}
    raise DataError(path, "PLY file has no vertex element", frame)


def read_ply_comments(path: str | Path) -> list[str]:
    """The ``comment`` lines of a PLY header, without the keyword."""
    path = Path(path)
    with open_regular(path, "PLY") as (handle, _size):
        try:
            head = handle.read(65536)
        except OSError as error:
            raise DataError(path, f"cannot read PLY ({error.strerror})") from error
    lines = head.split(b"end_header")[0].decode("ascii", "replace").splitlines()
    return [line[len("comment ") :].strip() for line in lines if line.startswith("comment ")]


def write_ply(path: str | Path, columns: dict[str, np.ndarray], comments: list[str] = ()) -> None:
    """Write (N,) columns as the vertex element of a binary little-endian PLY, atomically.

    ``comments`` become header ``comment`` lines (one line each)."""
    arrays = _columns(columns)
    n = len(next(iter(arrays.values()))) if arrays else 0
    with PlyWriter(path, {name: a.dtype for name, a in arrays.items()}, n, comments) as writer:
        writer.write(arrays)


def _columns(columns: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    arrays = {name: np.asarray(column).reshape(-1) for name, column in columns.items()}
    lengths = {len(a) for a in arrays.values()}
    if len(lengths) > 1:
        raise ValueError(
            f"PLY columns differ in length: { {k: len(a) for k, a in arrays.items()} }"
        )
    return arrays


class PlyWriter(CountedWriter):
    """A binary little-endian PLY of ``count`` vertices written in chunks, atomically: the
    header first (the count is known), then each ``write``; renamed into place only when all
    ``count`` vertices came (a short or long file is an error and leaves nothing)."""

    rows_are = "vertices"

    def __init__(
        self, path: str | Path, dtypes: dict[str, np.dtype], count: int, comments: list[str] = ()
    ):
        kinds = {
            name: np.dtype(d).str[1:] if np.dtype(d) != bool else "u1" for name, d in dtypes.items()
        }
        unknown = [name for name, k in kinds.items() if k not in _NAMES]
        if unknown:
            raise TypeError(
                f"PLY cannot store columns {unknown} of dtypes "
                f"{[str(np.dtype(dtypes[u])) for u in unknown]}"
            )
        self.table = np.dtype([(name, "<" + kind) for name, kind in kinds.items()])
        header = [
            "ply",
            "format binary_little_endian 1.0",
            "comment written by staticmap",
            *(f"comment {' '.join(str(c).split())}" for c in comments),
            f"element vertex {int(count)}",
        ]
        header += [f"property {_NAMES[kind]} {name}" for name, kind in kinds.items()]
        header.append("end_header\n")
        self._begin(path, count, "\n".join(header).encode("ascii"))

    def write(self, columns: dict[str, np.ndarray]) -> None:
        """Append vertices: one array per property, all of one length."""
        arrays = _columns(columns)
        n = len(next(iter(arrays.values()))) if arrays else 0
        table = np.empty(n, self.table)
        for name in self.table.names:
            table[name] = arrays[name]
        self._append(table.tobytes(), n)
