"""Records appended per xy area to files in a folder, read back one area at a time.

The build's scoring spreads the static map's points and the ground-truth queries over the
voxel index's xy areas (``staticmap.integrator.areas``): one pass writes them, then each area
is scored with only its own records in memory. The folder lies in the build's work folder,
which the build removes (also when it fails).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.integrator.keys import _OFFSET

_CODE_SHIFT = 24  # an area code: (x area + 1) << 24 | (y area + 1), both below 2**22


def area_codes(
    points: np.ndarray, voxel_size: float, bits: int, margin: int = 0
) -> tuple[np.ndarray, np.ndarray]:
    """(area code, row of ``points``) pairs: the area of each point's voxel (floor(p /
    voxel_size) in float64, as the scoring's look-ups compute it) and, with ``margin``, the
    areas whose border lies within ``margin`` voxels of it (a point near a corner: 4 areas)."""
    width = 1 << bits
    if not 0 <= margin <= width:
        raise ValueError(f"a margin of {margin} voxels needs areas at least as wide ({width})")
    voxel = np.floor(np.asarray(points, np.float64)[:, :2] / voxel_size).astype(np.int64)
    voxel += _OFFSET  # non-negative: >> is the area, the low bits the place inside it
    area = voxel >> bits
    inside = voxel - (area << bits)
    reach = {-1: inside < margin, 1: inside >= width - margin}
    codes, rows = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            near = np.ones(len(voxel), bool)
            if dx:
                near &= reach[dx][:, 0]
            if dy:
                near &= reach[dy][:, 1]
            row = np.flatnonzero(near)
            codes.append(((area[row, 0] + dx + 1) << _CODE_SHIFT) | (area[row, 1] + dy + 1))
            rows.append(row)
    return np.concatenate(codes), np.concatenate(rows)


class AreaSpill:
    """Records of one structured ``dtype`` appended to a file per area code."""

    def __init__(self, folder: Path | str, dtype: np.dtype):
        self.folder, self.dtype = Path(folder), np.dtype(dtype)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._counts: dict[int, int] = {}  # records per area
        self.records = 0  # written so far, over every area

    def _file(self, code: int) -> Path:
        return self.folder / f"{code:014x}.bin"

    def append(self, codes: np.ndarray, records: np.ndarray) -> None:
        """Append ``records[k]`` to the file of area ``codes[k]``, in their order."""
        order = np.argsort(codes, kind="stable")
        codes = codes[order]
        starts = np.r_[0, np.flatnonzero(codes[1:] != codes[:-1]) + 1, len(codes)]
        for start, stop in zip(starts[:-1].tolist(), starts[1:].tolist()):
            if start == stop:
                continue
            code = int(codes[start])
            with open(self._file(code), "ab") as handle:
                handle.write(np.ascontiguousarray(records[order[start:stop]]).tobytes())
            self._counts[code] = self._counts.get(code, 0) + stop - start
        self.records += len(codes)

    def codes(self) -> list[int]:
        """Every area holding a record, in ascending order (x area, then y area)."""
        return sorted(self._counts)

    def count(self, code: int) -> int:
        return self._counts.get(code, 0)

    def read(self, code: int, start: int = 0, count: int | None = None) -> np.ndarray:
        """Records ``start`` to ``start + count`` (default: all) of one area (none where it
        has none)."""
        size = self.count(code)
        count = size - start if count is None else min(count, size - start)
        if count <= 0:
            return np.empty(0, self.dtype)
        return np.fromfile(
            self._file(code), dtype=self.dtype, count=count, offset=start * self.dtype.itemsize
        )
