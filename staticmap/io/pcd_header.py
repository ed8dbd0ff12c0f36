"""The PCD v0.7 header: FIELDS, SIZE, TYPE, COUNT, WIDTH/HEIGHT/POINTS, VIEWPOINT, DATA."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from staticmap.errors import DataError

IDENTITY_VIEWPOINT = np.array([0, 0, 0, 1, 0, 0, 0], dtype=np.float64)
_KINDS = {"F": "f", "I": "i", "U": "u"}
MAX_HEADER_LINES = 64


@dataclass
class PcdHeader:
    """A parsed header; ``fields`` are made unique (PCL repeats ``_`` for padding)."""

    fields: list[str]
    sizes: list[int]
    types: list[str]
    counts: list[int]
    points: int
    viewpoint: np.ndarray
    data: str

    def dtype(self) -> np.dtype:
        return np.dtype(
            [
                (name, f"<{_KINDS[t]}{s}", (c,))
                for name, s, t, c in zip(self.fields, self.sizes, self.types, self.counts)
            ]
        )


def _unique(names: list[str]) -> list[str]:
    """PCL pads with repeated ``_`` fields; numpy needs unique names."""
    seen: dict[str, int] = {}
    out = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        out.append(name if seen[name] == 1 else f"{name}_{seen[name] - 1}")
    return out


def parse_header(path: Path, raw: bytes, frame: int | None = None) -> tuple[PcdHeader, int]:
    """The header and the byte offset where the data starts."""
    entries: dict[str, list[str]] = {}
    offset = 0
    for _ in range(MAX_HEADER_LINES):
        end = raw.find(b"\n", offset)
        line = raw[offset : len(raw) if end < 0 else end].decode("ascii", "replace").strip()
        offset = len(raw) if end < 0 else end + 1
        if not line or line.startswith("#"):
            continue
        key, *values = line.split()
        entries[key.upper()] = values
        if key.upper() == "DATA" or end < 0:
            break
    if "DATA" not in entries:
        raise DataError(path, "unreadable PCD header: no DATA line", frame)

    def ints(key: str, default: list[int] | None = None) -> list[int]:
        if key not in entries:
            if default is None:
                raise DataError(path, f"unreadable PCD header: no {key} line", frame)
            return default
        try:
            return [int(v) for v in entries[key]]
        except ValueError:
            raise DataError(
                path, f"unreadable PCD header: {key} {' '.join(entries[key])}", frame
            ) from None

    fields = entries.get("FIELDS")
    if not fields:
        raise DataError(path, "unreadable PCD header: no FIELDS line", frame)
    sizes = ints("SIZE")
    types = [t.upper() for t in entries.get("TYPE", [])]
    counts = ints("COUNT", [1] * len(fields))
    if not (len(sizes) == len(types) == len(counts) == len(fields)):
        raise DataError(
            path,
            f"unreadable PCD header: {len(fields)} FIELDS but {len(sizes)} SIZE, "
            f"{len(types)} TYPE and {len(counts)} COUNT entries",
            frame,
        )
    for name, size, kind in zip(fields, sizes, types):
        if kind not in _KINDS or size not in ((4, 8) if kind == "F" else (1, 2, 4, 8)):
            raise DataError(
                path, f"unreadable PCD header: field {name!r} has TYPE {kind} SIZE {size}", frame
            )
    width, height = ints("WIDTH", [-1])[0], ints("HEIGHT", [1])[0]
    points = ints("POINTS", [width * height])[0]
    if points < 0:
        raise DataError(path, "unreadable PCD header: no POINTS or WIDTH line", frame)
    if width >= 0 and points != width * height:
        raise DataError(
            path,
            f"unreadable PCD header: POINTS {points} but WIDTH x HEIGHT "
            f"{width} x {height} = {width * height}",
            frame,
        )
    try:
        viewpoint = np.array(entries.get("VIEWPOINT", IDENTITY_VIEWPOINT), dtype=np.float64)
    except ValueError:
        viewpoint = np.zeros(0)
    if viewpoint.shape != (7,):
        raise DataError(path, "unreadable PCD header: VIEWPOINT needs 7 numbers", frame)
    data = entries["DATA"][0].lower() if entries["DATA"] else ""
    header = PcdHeader(_unique(fields), sizes, types, counts, points, viewpoint, data)
    return header, offset
