"""The per-scan store on disk: what the free-space pass, the decision and the outputs read back.

Nothing of it stays in memory: every scan is written once by ``add_scan`` and read back one
scan at a time, memory-mapped (``np.load(mmap_mode="r")``), by this process or by the labeler
process (the files are plain ``.npy``). Per scan, in the integrator's work folder:

* ``scan_NNNNNN.npy``: every point, 17 bytes each: float32 xyz (exact: the ray end points and
  the map's output points are the input points), int32 voxel id (2**31 voxels is far beyond any
  map) and a flag byte (bit 0: moving by ground truth, bit 1: ground by the segmenter, bit 2: just above it,
  bit 3: under a flagged mover);
* ``kept_NNNNNN.npy``: the points under the per-voxel cap (the raw map's points of this scan),
  8 bytes each: int32 index into the scan and float32 intensity (only the map keeps intensity);
* ``log_odds_NNNNNN.npy``: float32 moving log-odds of every point, written with the scan or
  later (``set_log_odds``, labels from another process).

The sensor origin of every scan stays in memory (24 bytes a scan).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

POINT = np.dtype([("xyz", "<f4", (3,)), ("voxel", "<i4"), ("flags", "u1")])
KEPT = np.dtype([("point", "<i4"), ("intensity", "<f4")])
MOVING_GT = 1  # flag bit: moving by ground truth
GROUND = 2  # flag bit: a ground point (the build's segmenter)
NEAR_GROUND = 4  # flag bit: just above the ground (ground for MOS, not for free space)
CARRIED = 8  # flag bit: a ground point under a flagged mover (integrator.carried)


def mapped(path: Path) -> np.ndarray:
    """A store file memory-mapped read-only (an empty one, which cannot be mapped, read)."""
    try:
        return np.load(path, mmap_mode="r")
    except ValueError:  # "cannot mmap an empty file"
        return np.load(path)


def read_points(path: Path) -> tuple[np.ndarray, np.ndarray]:
    """(float32 xyz, int64 voxel ids) of one scan file, memory-mapped then copied (contiguous)."""
    records = mapped(path)
    return np.ascontiguousarray(records["xyz"]), records["voxel"].astype(np.int64)


def read_rays(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``read_points`` and each point's ground flag."""
    records = mapped(path)
    return (
        np.ascontiguousarray(records["xyz"]),
        records["voxel"].astype(np.int64),
        (records["flags"] & GROUND).astype(bool),
    )


class ScanStore:
    """Per-scan files under ``folder``: write once, read one scan at a time."""

    def __init__(self, folder: Path):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.origins: dict[int, np.ndarray] = {}

    def scan_file(self, index: int) -> Path:
        return self.folder / f"scan_{index:06d}.npy"

    def _kept_file(self, index: int) -> Path:
        return self.folder / f"kept_{index:06d}.npy"

    def _log_odds_file(self, index: int) -> Path:
        return self.folder / f"log_odds_{index:06d}.npy"

    def write(
        self,
        index: int,
        xyz: np.ndarray,
        voxel: np.ndarray,
        origin: np.ndarray,
        moving_gt: np.ndarray,
        kept: np.ndarray,
        intensity: np.ndarray,
        ground: np.ndarray | None = None,
        near_ground: np.ndarray | None = None,
        carried: np.ndarray | None = None,
    ) -> None:
        """One scan: every point, and which of them the map keeps (``kept``, a bool mask);
        ``ground``, ``near_ground``, ``carried``: which are ground points, just above it, and
        under a flagged mover (None: none)."""
        if len(voxel) and int(voxel.max()) >= 2**31:
            raise OverflowError(f"voxel id {int(voxel.max())} does not fit the store's int32")
        records = np.empty(len(xyz), POINT)
        records["xyz"], records["voxel"] = xyz, voxel
        records["flags"] = np.asarray(moving_gt, bool) * MOVING_GT
        for flag, bit in ((ground, GROUND), (near_ground, NEAR_GROUND), (carried, CARRIED)):
            if flag is not None:
                records["flags"] |= np.asarray(flag, bool) * np.uint8(bit)
        np.save(self.scan_file(index), records)
        chosen = np.flatnonzero(kept)
        map_part = np.empty(len(chosen), KEPT)
        map_part["point"], map_part["intensity"] = chosen, np.asarray(intensity)[chosen]
        np.save(self._kept_file(index), map_part)
        self.origins[index] = np.asarray(origin, np.float64).reshape(3)

    def write_log_odds(self, index: int, log_odds: np.ndarray) -> None:
        np.save(self._log_odds_file(index), np.asarray(log_odds, np.float32))

    def write_carried(self, index: int, carried: np.ndarray) -> None:
        """Set the CARRIED bit of a stored scan's points (found once its log-odds came)."""
        records = np.load(self.scan_file(index))
        records["flags"] = (records["flags"] & np.uint8(~CARRIED & 0xFF)) | (
            np.asarray(carried, bool) * np.uint8(CARRIED)
        )
        np.save(self.scan_file(index), records)

    def voxel(self, index: int) -> np.ndarray:
        """The int64 voxel id of every point of one scan."""
        return mapped(self.scan_file(index))["voxel"].astype(np.int64)

    def read(self, index: int) -> dict[str, np.ndarray]:
        """One scan: points, voxel (int64), origin, log_odds, moving_gt, kept (indices) and
        intensity (of the kept points). Copies of memory-mapped rows: the map is released."""
        records, map_part = mapped(self.scan_file(index)), mapped(self._kept_file(index))
        return {
            "points": np.ascontiguousarray(records["xyz"]),
            "voxel": records["voxel"].astype(np.int64),
            "origin": self.origins[index],
            "log_odds": np.load(self._log_odds_file(index)),
            "moving_gt": (records["flags"] & MOVING_GT).astype(bool),
            "ground": (records["flags"] & GROUND).astype(bool),
            "mos_ground": (records["flags"] & (GROUND | NEAR_GROUND)).astype(bool),
            "carried": (records["flags"] & CARRIED).astype(bool),
            "kept": map_part["point"].astype(np.int64),
            "intensity": np.ascontiguousarray(map_part["intensity"]),
        }

    def read_kept(self, index: int) -> dict[str, np.ndarray]:
        """``read``'s points, voxel, log_odds and moving_gt of the kept points only (the map's
        points of the scan: the rows of the others are not copied), and their intensity."""
        records, map_part = mapped(self.scan_file(index)), mapped(self._kept_file(index))
        kept = map_part["point"].astype(np.int64)
        rows = records[kept]  # the kept records, copied once
        return {
            "points": np.ascontiguousarray(rows["xyz"]),
            "voxel": rows["voxel"].astype(np.int64),
            "origin": self.origins[index],
            "log_odds": np.load(self._log_odds_file(index))[kept],
            "moving_gt": (rows["flags"] & MOVING_GT).astype(bool),
            "ground": (rows["flags"] & GROUND).astype(bool),
            "mos_ground": (rows["flags"] & (GROUND | NEAR_GROUND)).astype(bool),
            "carried": (rows["flags"] & CARRIED).astype(bool),
            "intensity": np.ascontiguousarray(map_part["intensity"]),
        }
