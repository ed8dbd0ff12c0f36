"""Growing columns of the map's points (append per scan, concatenate once)."""

from __future__ import annotations

import numpy as np


class PointStore:
    """Column lists of the points the map keeps: xyz, intensity, voxel id, log-odds, origin."""

    COLUMNS = {"xyz": np.float32, "intensity": np.float32, "voxel": np.int64,
               "log_odds": np.float32, "scan": np.int32, "point": np.int32, "moving_gt": bool}

    def __init__(self) -> None:
        self._parts: dict[str, list[np.ndarray]] = {name: [] for name in self.COLUMNS}
        self._frozen: dict[str, np.ndarray] | None = None
        self.size = 0

    def append(self, **columns: np.ndarray) -> None:
        self._frozen = None
        for name, dtype in self.COLUMNS.items():
            self._parts[name].append(np.asarray(columns[name], dtype=dtype))
        self.size += len(columns["xyz"])

    def column(self, name: str) -> np.ndarray:
        if self._frozen is None:
            self._frozen = {}
            for name_, dtype in self.COLUMNS.items():
                parts = self._parts[name_]
                empty = np.empty((0, 3) if name_ == "xyz" else 0, dtype)
                self._frozen[name_] = np.concatenate(parts) if parts else empty
                self._parts[name_] = [self._frozen[name_]]
        return self._frozen[name]
