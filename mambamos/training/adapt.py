"""Fine-tuning MambaMOS on one drive with per-point targets that leave points out (self-adaptation).

The targets come from elsewhere (``staticmap.adapt`` derives them from the map's evidence): per
scan an (N,) array of MOS classes, 0 where the point is left out of the loss. Windows are built
as in training (``mambamos.training.dataset.build_sample``: the official augmentations, random voxel
picks, sphere crop) and every step is ``mambamos.training.train.train_step``: CE + Lovasz with class 0
ignored, AdamW with the block groups at 0.1x, a OneCycle schedule over the planned steps.
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass
from typing import Sequence as Seq

import numpy as np
import torch
from tqdm import tqdm

from mambamos.data import scans_to_current_frame, unit_intensity, window_frames
from mambamos.errors import DataError
from mambamos.inference.evaluate import Counts
from mambamos.inference.predict import predict_window
from mambamos.labels import MOS_IGNORED, MOS_MOVING, MOS_STATIC
from mambamos.model import MambaMOS
from mambamos.training.dataset import Sample, build_sample, collate_samples
from mambamos.training.train import TrainSettings, make_optimizer, train_step

log = logging.getLogger(__name__)


@dataclass
class FineTuneSettings:
    steps: int = 240
    max_seconds: float = 540.0  # stop early, whatever ``steps`` says (the schedule spans ``steps``)
    lr: float = 3e-4
    max_voxels: int | None = 14_000
    crop_rate: float = 0.8
    seed: int = 0


class TargetWindows(torch.utils.data.Dataset):
    """Training windows ending at ``frames`` of ``sequence``, with ``targets[k]`` for scan k."""

    def __init__(
        self,
        sequence,
        poses: np.ndarray,
        targets: Seq[np.ndarray],
        frames: Seq[int],
        num_scans: int,
        grid_size: float,
        max_voxels: int | None = None,
        crop_rate: float = 0.8,
        seed: int = 0,
    ):
        if len(targets) != len(sequence) or len(poses) != len(sequence):
            raise DataError(
                getattr(sequence, "path", None),
                f"{len(targets)} targets and {len(poses)} poses for {len(sequence)} scans",
            )
        self.sequence, self.poses, self.targets, self.frames = (
            sequence,
            poses,
            targets,
            list(frames),
        )
        self.num_scans, self.grid_size, self.max_voxels = num_scans, grid_size, max_voxels
        self.crop_rate, self.seed, self.epoch = crop_rate, seed, 0

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, index: int) -> Sample:
        frames = window_frames(self.frames[index], self.num_scans)
        scans = [self.sequence[k] for k in frames]
        for k, scan in zip(frames, scans):
            if len(self.targets[k]) != len(scan.points):
                raise DataError(
                    getattr(self.sequence, "path", None),
                    f"{len(self.targets[k])} targets for {len(scan.points)} points",
                    frame=k,
                )
        rng = np.random.default_rng([self.seed, self.epoch, index])
        points = scans_to_current_frame(scans, [self.poses[k] for k in frames])
        intensities = [unit_intensity(s.intensity, len(s.points)) for s in scans]
        return build_sample(
            points,
            intensities,
            [self.targets[k] for k in frames],
            self.grid_size,
            self.num_scans,
            rng,
            augment=True,
            crop_rate=self.crop_rate,
            max_voxels=self.max_voxels,
        )


@dataclass
class FineTuneResult:
    steps: int
    seconds: float
    loss_first: float  # mean loss of the first tenth of the steps
    loss_last: float  # and of the last tenth


def fine_tune(
    model: MambaMOS, windows: TargetWindows, settings: FineTuneSettings, progress: bool = True
) -> FineTuneResult:
    """Train ``model`` in place on ``windows``; stops at ``steps`` or ``max_seconds``."""
    if len(windows) == 0:
        raise ValueError("no training windows to fine-tune on")
    device = next(model.parameters()).device
    # OneCycle warms up over 5 % of its steps and needs two of them: short runs span 41 steps.
    schedule = max(settings.steps, 41)
    optimizer, scheduler = make_optimizer(
        model, settings.lr, TrainSettings(data=[], out=""), schedule
    )
    scaler = torch.amp.GradScaler("cuda", enabled=False)
    rng = np.random.default_rng(settings.seed)
    losses: list[float] = []
    started = time.monotonic()
    model.train()
    order: list[int] = []
    with tqdm(total=settings.steps, desc="adapting", unit="step", disable=not progress) as bar:
        while len(losses) < settings.steps and time.monotonic() - started < settings.max_seconds:
            if not order:  # a fresh permutation per pass over the windows
                windows.epoch += 1
                order = list(rng.permutation(len(windows)))
            point, target = collate_samples([windows[order.pop()]])
            step = train_step(
                model, point.to(device), target.to(device), optimizer, scheduler, scaler
            )
            losses.append(float(step["loss"].detach()))
            bar.update(1)
            bar.set_postfix(loss=f"{losses[-1]:.3f}")
    model.eval()
    seconds = time.monotonic() - started
    tenth = max(len(losses) // 10, 1)
    result = FineTuneResult(
        steps=len(losses),
        seconds=seconds,
        loss_first=float(np.mean(losses[:tenth])) if losses else float("nan"),
        loss_last=float(np.mean(losses[-tenth:])) if losses else float("nan"),
    )
    log.info(
        "fine-tuned %d steps in %.0f s (loss %.3f -> %.3f)",
        result.steps,
        seconds,
        result.loss_first,
        result.loss_last,
    )
    return result


def target_score(
    model: MambaMOS,
    sequence,
    poses: np.ndarray,
    targets: Seq[np.ndarray],
    frames: Seq[int],
    progress: bool = False,
) -> dict:
    """How the model's current-scan predictions agree with the targets on ``frames``.

    ``score`` is the mean IoU of the moving and static classes over the targeted points (the
    classes present); ``flagged`` is the share of all points predicted moving."""
    moving, static = Counts(), Counts()  # the evaluator's tallies, one per class
    flagged = points = 0
    for frame in tqdm(frames, desc="checking", unit="scan", disable=not progress):
        window = window_frames(frame, model.config.num_scans)
        probs = predict_window(model, [sequence[k] for k in window], [poses[k] for k in window])[0]
        predicted_moving = np.argmax(probs, axis=1) == MOS_MOVING
        target = np.asarray(targets[frame])
        flagged += int(predicted_moving.sum())
        points += len(predicted_moving)
        labelled = target != MOS_IGNORED
        moving.add(predicted_moving[labelled], target[labelled] == MOS_MOVING)
        static.add(~predicted_moving[labelled], target[labelled] == MOS_STATIC)
    ious = [counts.scores()["iou"] for counts in (moving, static) if counts.tp + counts.fn > 0]
    return {
        "score": 100.0 * float(np.mean(ious)) if ious else float("nan"),
        "moving_iou": 100.0 * (moving.scores()["iou"] or 0.0),
        "flagged": 100.0 * flagged / max(points, 1),
        "frames": len(frames),
    }
