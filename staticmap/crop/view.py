"""The sensor-frame crop before every stage: too-near returns and the ego vehicle's own.

A roof-mounted sensor sees its own car: the roof around it, a mount, the hood and the trunk. In
the sensor frame those returns stay put while the car drives, so stacked into the world they
leave a trail along the path (nuScenes: 7-9 k returns a scan within 2.5 m of the sensor).
``CroppedView`` drops them from every scan it hands out: odometry, MOS and the map all read the
build's sequence through it, so they see the same points (odometry's own range mask comes on
top). A cropped point stays in ``Scan.kept`` as dropped, so ``labels/`` gives it label 0.

What is cropped (``CropConfig``): points nearer than ``min_range``; with ``ego`` "box" or
"auto" the points in ``box`` (metres, sensor frame: within the car's roof whatever the axes'
convention); with "auto" also the cells that ``crop.ego.detect_ego_cells`` finds hit in place
across the drive.
"""

from __future__ import annotations

from typing import Iterator, Literal

import numpy as np
from pydantic import BaseModel, Field

from staticmap.scan import Scan


class CropConfig(BaseModel):
    min_range: float = Field(
        1.0,
        ge=0.0,
        description="metres: nearer returns are dropped before any stage. Half of "
        "nuScenes' ego returns lie within 0.5 m (zero points); its nearest other returns are at "
        "1.2 m, the simulator drops returns within 1.5 m and a roof-mounted HDL-64 sees nothing "
        "within 2.5 m",
    )
    ego: Literal["auto", "box", "off"] = Field(
        "auto",
        description="the ego vehicle's own returns: auto (the box and the cells hit in "
        "place across the drive, crop.ego), box (the box only) or off",
    )
    box: tuple[float, float, float, float, float, float] = Field(
        (-0.9, -0.9, -1.2, 0.9, 0.9, 0.3),
        description="x, y, z minimum then maximum (metres, "
        "sensor frame) of the returns cropped as the car's own: the roof under a roof-mounted "
        "sensor, 0.9 m to every side (within half a car's width, so both x-forward and y-forward "
        "frames fit) and down to 1.2 m below it; the car's body blocks every view of what is "
        "there",
    )
    auto_range: float = Field(
        3.5,
        gt=0.0,
        description="metres, horizontal: ego cells are looked for this near the "
        "sensor (a roof sensor is at most about 3 m from a bumper)",
    )
    auto_cell: float = Field(0.2, gt=0.0, description="metres: the cells of the auto search")
    auto_samples: int = Field(
        60, ge=4, description="scans (spread over the drive) the auto search counts hits in"
    )
    auto_min_share: float = Field(
        0.05,
        gt=0.0,
        le=1.0,
        description="share of the sampled scans that must hit a cell: a "
        "world object within auto_range of a driving car is there for a few scans only, while "
        "the car's own returns come back in many (the simulator's in 1-60 % of the scans)",
    )
    auto_min_scans: int = Field(3, ge=1, description="sampled scans that must hit a cell")
    auto_spread: float = Field(
        0.5,
        gt=0.0,
        le=1.0,
        description="a cell's first and last hit must lie this share of "
        "the sampled drive apart: a car waiting beside a wall for a while does not make the "
        "wall its own",
    )
    auto_ground_clearance: float = Field(
        0.3,
        ge=0.0,
        description="metres above the ground (estimated in the sensor frame): "
        "lower cells are never the car's. Ground rings come back in place in every scan on a "
        "flat road; bumpers are higher",
    )


def crop_mask(
    points: np.ndarray, config: CropConfig, cells: "EgoCells | None" = None
) -> np.ndarray:
    """(N,) True for the points the crop keeps."""
    points = np.asarray(points, np.float32)
    with np.errstate(invalid="ignore"):
        keep = np.einsum("ij,ij->i", points, points) > np.float32(config.min_range) ** 2
    if config.ego != "off":
        low, high = np.asarray(config.box[:3]), np.asarray(config.box[3:])
        keep &= ~((points >= low) & (points <= high)).all(axis=1)
    if cells is not None:
        keep &= ~cells.contains(points)
    return keep


class EgoCells:
    """A dense boolean grid of sensor-frame cells that hold the ego vehicle's returns; no
    point below ``floor`` (z, metres: the ground's clearance) is among them."""

    def __init__(self, occupied: np.ndarray, low: np.ndarray, cell: float, floor: float = -np.inf):
        self.occupied, self.low, self.cell = occupied, np.asarray(low, np.float64), float(cell)
        self.floor = float(floor)

    def contains(self, points: np.ndarray) -> np.ndarray:
        index = np.floor((np.asarray(points, np.float64) - self.low) / self.cell)
        shape = np.array(self.occupied.shape)
        inside = ((index >= 0) & (index < shape)).all(axis=1) & (points[:, 2] >= self.floor)
        found = np.zeros(len(points), bool)
        i = index[inside].astype(np.int64)
        found[inside] = self.occupied[i[:, 0], i[:, 1], i[:, 2]]
        return found

    @property
    def count(self) -> int:
        return int(self.occupied.sum())


class CroppedView:
    """A Sequence whose scans have the crop's points dropped (marked in ``Scan.kept``).

    ``cropped``: scan index -> points cropped, for the scans read through this view."""

    def __init__(self, sequence, config: CropConfig, cells: EgoCells | None = None):
        self.sequence, self.config, self.cells = sequence, config, cells
        self.format, self.path = sequence.format, sequence.path
        self.poses = getattr(sequence, "poses", None)
        self.frames = getattr(sequence, "frames", None)
        self.timestamps = getattr(sequence, "timestamps", None)
        self.cropped: dict[int, int] = {}

    def __len__(self) -> int:
        return len(self.sequence)

    def __getitem__(self, index: int) -> Scan:
        scan = self.sequence[index]
        keep = crop_mask(scan.points, self.config, self.cells)
        self.cropped[scan.index] = int(len(keep) - keep.sum())
        if keep.all():
            return scan
        kept = np.zeros(scan.input_points, bool)
        kept[np.flatnonzero(scan.kept) if scan.kept is not None else np.arange(len(keep))] = keep
        cropped = scan.select(keep)
        cropped.kept = kept
        return cropped

    def __iter__(self) -> Iterator[Scan]:
        for index in range(len(self)):
            yield self[index]

    @property
    def has_labels(self) -> bool:
        return bool(self.sequence.has_labels)

    def summary(self) -> dict:
        """What the crop did, for report.json."""
        return {
            "mode": self.config.ego,
            "min_range": self.config.min_range,
            "ego_cells": 0 if self.cells is None else self.cells.count,
            "cell_size": self.config.auto_cell,
            "scans": len(self.cropped),
        }

    @property
    def total_cropped(self) -> int:
        return int(sum(self.cropped.values()))
