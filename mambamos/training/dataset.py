"""Multi-scan training samples from SemanticKITTI-layout sequences (real or simulated).

A sample of frame ``k`` is the window of scans ``k, k-1, ..., k-F+1`` (indices clamped at 0, so
the start of a sequence repeats frame 0, as the official loader), moved into the sensor frame of
scan ``k`` with the poses, with features x, y, z, intensity, tn (tn = 0 for the current scan).
Every scan's points carry their own labels mapped to the 4 MOS classes. Training samples are
augmented, grid sampled (one random point per voxel) and sphere cropped.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence as Seq

import numpy as np
import torch

from mambamos.data import (
    collate,
    keyframe_times,
    scans_to_current_frame,
    unit_intensity,
    window_frames,
)
from mambamos.errors import DataError
from mambamos.labels import mos_classes
from mambamos.ops.grid import grid_sample
from mambamos.point import Point
from mambamos.training.augment import augment_points, sphere_crop
from mambamos.training.window import Window
from mambamos.training.window_augment import (
    WindowAugmentConfig,
    at_rest,
    augment_window,
    window_offsets,
)

log = logging.getLogger(__name__)


@dataclass
class Sample:
    point: Point  # one voxel per row, batch index 0
    target: torch.Tensor  # (M,) MOS class of each voxel's kept point


def build_sample(
    points: Seq[np.ndarray],
    intensities: Seq[np.ndarray],
    classes: Seq[np.ndarray],
    grid_size: float,
    num_scans: int,
    rng: np.random.Generator,
    augment: bool = True,
    crop_rate: float = 0.8,
    max_voxels: int | None = None,
    keyframes: bool = False,
) -> Sample:
    """Merge a window (already in the current frame), augment, grid sample, crop. Keyframe
    windows take each voxel's point from a random scan among those in it, as prediction does
    (``mambamos.data.representative_mode``)."""
    xyz = np.concatenate([np.asarray(p, np.float32).reshape(-1, 3) for p in points])
    inten = np.concatenate([np.asarray(i, np.float32).reshape(-1) for i in intensities])
    tn = np.concatenate([np.full(len(p), i, np.int64) for i, p in enumerate(points)])
    target = np.concatenate([np.asarray(c, np.int64).reshape(-1) for c in classes])
    if augment:
        xyz = augment_points(xyz, rng)
    generator = torch.Generator().manual_seed(int(rng.integers(1 << 62)))
    mode = ("scan" if keyframes else "random") if augment else "first"
    sampled = grid_sample(
        torch.from_numpy(xyz), grid_size, mode=mode, generator=generator, scans=torch.from_numpy(tn)
    )
    index = sampled.index.numpy()
    grid_coord = sampled.grid_coord
    if augment or max_voxels is not None:
        kept = sphere_crop(xyz[index], rng, crop_rate if augment else 1.0, max_voxels)
        index, grid_coord = index[kept], grid_coord[torch.from_numpy(kept)]
        grid_coord = grid_coord - grid_coord.min(dim=0).values
    coord = torch.from_numpy(xyz[index])
    feat = torch.cat(
        [
            coord,
            torch.from_numpy(inten[index])[:, None],
            torch.from_numpy(tn[index]).float()[:, None],
        ],
        dim=1,
    )
    point = Point(
        coord=coord,
        grid_coord=grid_coord,
        batch=torch.zeros(len(index), dtype=torch.long),
        tn=torch.from_numpy(tn[index]),
        feat=feat,
        num_scans=num_scans,
    )
    return Sample(point=point, target=torch.from_numpy(target[index]))


class MultiScanDataset(torch.utils.data.Dataset):
    """All frames of the given labelled sequences as multi-scan samples.

    ``augment`` switches the training transforms (and random voxel picks) on; ``set_epoch``
    changes the random draws, which are otherwise fixed per (seed, epoch, index). ``ego``: the
    sensor-frame crop of ``mambamos predict`` (``frontend.sensor_cropped``: "auto", "box",
    "off") on every scan, so the network trains on what it will read; None: every return.
    """

    def __init__(
        self,
        paths: Seq[str | Path],
        num_scans: int = 8,
        grid_size: float = 0.09,
        augment: bool = True,
        crop_rate: float = 0.8,
        max_voxels: int | None = None,
        seed: int = 0,
        cache_scans: bool = False,
        window_augment: WindowAugmentConfig | None = None,
        ego: str | None = None,
    ):
        from mambamos.frontend import sensor_cropped
        from staticmap.datasets import open_sequence

        if not paths:
            raise ValueError("no training sequences given")
        self.sequences = []
        for path in paths:
            sequence = open_sequence(path)
            if not sequence.has_labels:
                raise DataError(path, "sequence has no labels (labels/*.label) to train on")
            if sequence.poses is None:
                raise DataError(path, "sequence has no poses (poses.txt) to build scan windows")
            self.sequences.append(sensor_cropped(sequence, ego))
        self.items = [
            (s, k) for s, sequence in enumerate(self.sequences) for k in range(len(sequence))
        ]
        self.num_scans, self.grid_size, self.augment = num_scans, grid_size, augment
        self.crop_rate, self.max_voxels, self.seed, self.epoch = crop_rate, max_voxels, seed, 0
        self.cache: dict[tuple[int, int], object] | None = {} if cache_scans else None
        self.window_augment = window_augment if augment else None
        # Keyframe sequences (nuScenes' 2 Hz) already are what strides imitate: their windows are
        # taken at their own rate, never strided further.
        self.keyframes = [keyframe_sequence(sequence) for sequence in self.sequences]
        log.info("%d samples from %d sequences", len(self.items), len(self.sequences))

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def __len__(self) -> int:
        return len(self.items)

    def _scan(self, s: int, frame: int):
        if self.cache is None:
            return self.sequences[s][frame]
        if (s, frame) not in self.cache:
            self.cache[(s, frame)] = self.sequences[s][frame]
        return self.cache[(s, frame)]

    def __getitem__(self, index: int) -> Sample:
        s, frame = self.items[index]
        rng = np.random.default_rng([self.seed, self.epoch, index])
        if self.window_augment is None:
            frames = window_frames(frame, self.num_scans)
        else:
            config = (
                replace(self.window_augment, stride=0.0)
                if self.keyframes[s]
                else self.window_augment
            )
            frames = [
                max(frame - offset, 0) for offset in window_offsets(rng, self.num_scans, config)
            ]
        scans = [self._scan(s, k) for k in frames]
        for offset, scan in zip(frames, scans):
            if scan.labels is None:
                raise DataError(self.sequences[s].path, "scan has no labels", frame=offset)
        if self.window_augment is not None:
            window = augment_window(scan_window(scans), rng, self.window_augment)
            points, intensities, classes = window.points, window.intensity, window.classes
            if len(window) == 1:  # one scan alone holds no evidence of motion
                classes = [at_rest(classes[0])]
        else:
            points = scans_to_current_frame(scans)
            intensities = [unit_intensity(scan.intensity, len(scan.points)) for scan in scans]
            classes = [mos_classes(scan.labels) for scan in scans]
        return build_sample(
            points,
            intensities,
            classes,
            self.grid_size,
            self.num_scans,
            rng,
            self.augment,
            self.crop_rate,
            self.max_voxels,
            self.keyframes[s],
        )


def keyframe_sequence(sequence) -> bool:
    """Whether the sequence's scans are keyframes (``mambamos.data.keyframe_times``)."""
    return keyframe_times(getattr(sequence, "timestamps", None))


def scan_window(scans: Seq) -> Window:
    """A :class:`Window` of labelled, posed scans (current first) in the current scan's frame."""
    points = scans_to_current_frame(scans)
    to_current = np.linalg.inv(np.asarray(scans[0].pose, dtype=np.float64))
    origins = np.stack(
        [(to_current @ np.asarray(scan.pose, dtype=np.float64))[:3, 3] for scan in scans]
    )
    seconds = np.array([scans[0].timestamp - scan.timestamp for scan in scans], dtype=np.float64)
    if len(scans) > 1 and not np.any(seconds > 0):  # no times: KITTI's 10 Hz
        seconds = 0.1 * np.array([scans[0].index - scan.index for scan in scans], dtype=np.float64)
    labels = [np.asarray(scan.labels, dtype=np.int64) for scan in scans]
    return Window(
        points=points,
        intensity=[unit_intensity(scan.intensity, len(scan.points)) for scan in scans],
        classes=[mos_classes(label) for label in labels],
        semantic=[label & 0xFFFF for label in labels],
        instance=[label >> 16 for label in labels],
        origins=origins,
        seconds=np.maximum(seconds, 0.0),
    )


def collate_samples(samples: Seq[Sample]) -> tuple[Point, torch.Tensor]:
    """A batch: the collated Point and the concatenated voxel targets."""
    return collate([s.point for s in samples]), torch.cat([s.target for s in samples])
