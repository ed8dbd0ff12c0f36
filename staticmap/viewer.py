"""What ``staticmap view`` shows: a build's raw map split into kept and removed points, and
the sensor path, read from the build's output folder.

``static_map.ply`` holds the kept points of ``raw_map.ply`` in the same order (both are
written in one pass, chunk by chunk), so the removed points are the raw points that the static
map does not hold: counted as a multiset of exact coordinates, which needs no labels and no
k-d tree.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from staticmap.errors import DataError
from staticmap.pipeline.files import FILES


@dataclass
class MapView:
    """A build's map: every raw point, which of them were removed, and the sensor path."""

    points: np.ndarray  # (n, 3) float32, the raw map
    removed: np.ndarray  # (n,) bool
    path: np.ndarray  # (k, 3) sensor positions, the maps' frame

    @property
    def static(self) -> np.ndarray:
        return self.points[~self.removed]


def find_build(out: str | Path) -> Path:
    """The build folder at ``out``: the folder itself, or the demo's ``out/map``."""
    out = Path(out)
    if not out.is_dir():
        raise DataError(out, "not a folder: pass the --out folder of a build")
    if not (out / FILES["raw map"]).is_file() and (out / "map" / FILES["raw map"]).is_file():
        return out / "map"
    for name in (FILES["raw map"], FILES["static map"]):
        if not (out / name).is_file():
            raise DataError(out, f"no {name} here: pass the --out folder of a build")
    return out


def load_map_view(out: str | Path) -> MapView:
    """The raw map, the removed flags and the sensor path of the build in folder ``out``."""
    from staticmap.io.kitti import read_kitti_poses

    out = find_build(out)
    raw, static = _read_xyz(out / FILES["raw map"]), _read_xyz(out / FILES["static map"])
    poses_file = out / FILES["poses"]
    path = read_kitti_poses(poses_file)[:, :3, 3] if poses_file.is_file() else np.zeros((0, 3))
    return MapView(raw, removed_points(raw, static), path)


def _read_xyz(path: Path) -> np.ndarray:
    from staticmap.io.ply import read_ply

    columns = read_ply(path)
    if not {"x", "y", "z"} <= set(columns):
        raise DataError(path, "the map has no x, y, z columns")
    return np.stack([columns["x"], columns["y"], columns["z"]], axis=1).astype(np.float32)


def removed_points(raw: np.ndarray, static: np.ndarray) -> np.ndarray:
    """Flags of the ``raw`` points that ``static`` does not hold (by exact coordinates, each
    static point accounting for one raw point with its coordinates)."""
    raw_keys, static_keys = _keys(raw), _keys(static)
    order = np.lexsort(raw_keys.T[::-1])
    ordered = raw_keys[order]
    # first position of each distinct key in the sorted raw keys, and each point's rank in it
    new = np.r_[True, (ordered[1:] != ordered[:-1]).any(axis=1)]
    starts = np.flatnonzero(new)
    group = np.cumsum(new) - 1
    rank = np.arange(len(ordered)) - starts[group]
    kept = np.zeros(len(starts), np.int64)
    if len(static_keys):
        distinct, counts = np.unique(static_keys, axis=0, return_counts=True)
        where = _find_rows(ordered[starts], distinct)
        if (where < 0).any():
            raise DataError(
                None,
                f"{int((where < 0).sum()):,} static map points are not in the "
                "raw map: the two maps are of different builds",
            )
        kept[where] = counts
    removed = np.empty(len(raw), bool)
    removed[order] = rank >= kept[group]
    return removed


def _keys(points: np.ndarray) -> np.ndarray:
    """Each point's coordinates as three exact integers (its float32 bits)."""
    return np.ascontiguousarray(points[:, :3], dtype=np.float32).view(np.uint32)


def _find_rows(table: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """The index in the lexicographically sorted, distinct ``table`` of each of ``rows``
    (-1 where absent)."""
    if not len(table):
        return np.full(len(rows), -1, np.int64)
    index = np.minimum(np.searchsorted(_packed(table), _packed(rows)), len(table) - 1)
    return np.where((table[index] == rows).all(axis=1), index, -1)


def _packed(keys: np.ndarray) -> np.ndarray:
    """Rows of three uint32 as one sortable structured value (lexicographic order)."""
    keys = np.ascontiguousarray(keys, dtype=np.uint32)
    return keys.view([("x", np.uint32), ("y", np.uint32), ("z", np.uint32)]).ravel()
