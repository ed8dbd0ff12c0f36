"""One training window: its scans in the current sensor frame, newest (current) scan first."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

GROUND_SEMANTICS = (
    40,
    44,
    48,
    49,
    60,
    72,
)  # road, parking, sidewalk, other-ground, lane-marking, terrain


@dataclass
class Window:
    """The scans of one window in the current sensor frame, current scan first."""

    points: list[np.ndarray]  # (n_i, 3) float32
    intensity: list[np.ndarray]  # (n_i,) float32
    classes: list[np.ndarray]  # (n_i,) int64 MambaMOS classes
    semantic: list[np.ndarray]  # (n_i,) SemanticKITTI semantic ids
    instance: list[np.ndarray]  # (n_i,) instance ids (0: none)
    origins: np.ndarray  # (F, 3) each scan's sensor origin in the current frame
    seconds: np.ndarray  # (F,) time of each scan before the current one (>= 0)

    def __len__(self) -> int:
        return len(self.points)

    def scan(self, i: int) -> tuple[np.ndarray, ...]:
        """Scan ``i``'s per-point arrays: points, intensity, classes, semantic, instance."""
        return (
            self.points[i],
            self.intensity[i],
            self.classes[i],
            self.semantic[i],
            self.instance[i],
        )

    def map(self, function) -> "Window":
        """A window whose every per-scan list went through ``function(i, point_arrays) -> arrays``."""
        out = [function(i, self.scan(i)) for i in range(len(self))]
        return replace(
            self,
            points=[o[0] for o in out],
            intensity=[o[1] for o in out],
            classes=[o[2] for o in out],
            semantic=[o[3] for o in out],
            instance=[o[4] for o in out],
        )
