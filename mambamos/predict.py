"""Moving-object prediction with a trained MambaMOS (the API the map integrator calls).

``predict_window(model, scans, poses)`` takes a window of scans, ``scans[0]`` the current one and
``scans[i]`` its i-th predecessor, with sensor-to-world poses (or each scan's own ``pose``), and
returns for **every scan of the window** the per-point class probabilities (n_i, 4) over
(unlabeled, static, movable, moving); ``moving_probability`` is column 3. The window is voxelized
at the model's grid size (first point of each voxel) and every raw point takes the prediction of
its voxel. ``predict_sequence`` runs the official protocol: each frame is the current scan of the
window of itself and its F-1 predecessors (clamped at the start of the sequence).
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Iterator, Sequence as Seq

import numpy as np
import torch
from tqdm import tqdm

from mambamos.data import scans_to_current_frame, window_to_point
from mambamos.dataset import read_window
from mambamos.model import MambaMOS

log = logging.getLogger(__name__)
MOVING = 3
STATIC_ID, MOVING_ID = 9, 251  # SemanticKITTI ids written to .label files


def _device(model: MambaMOS) -> torch.device:
    return next(model.parameters()).device


@torch.inference_mode()
def predict_window(model: MambaMOS, scans: Seq, poses: Seq[np.ndarray] | None = None,
                   seed: int = 0) -> list[np.ndarray]:
    """Class probabilities (n_i, 4) of every point of every scan of the window."""
    from mambamos.distributed import point_to

    if not scans:
        raise ValueError("a window needs at least one scan")
    model.eval()
    points = scans_to_current_frame(scans, poses)
    intensities = [scan.intensity for scan in scans]
    # Random voxel representatives, as in training: taking the first point of each voxel would
    # give every voxel the current scan touches tn = 0, a pattern training only shows for
    # surfaces no earlier scan saw (moving objects), and parked cars would come out moving.
    # A fixed seed keeps the prediction deterministic.
    generator = torch.Generator().manual_seed(seed)
    point, inverse = window_to_point(points, intensities, grid_size=model.config.grid_size,
                                     num_scans=model.config.num_scans, generator=generator,
                                     mode="random")
    logits = model(point_to(point, _device(model)))
    probs = torch.softmax(logits.float(), dim=1).cpu()[inverse].numpy()
    sizes = np.cumsum([0] + [len(p) for p in points])
    return [probs[sizes[i]:sizes[i + 1]] for i in range(len(points))]


def moving_probability(probs: np.ndarray) -> np.ndarray:
    return np.asarray(probs)[:, MOVING]


def to_semantic_kitti(probs: np.ndarray) -> np.ndarray:
    """uint32 labels: 251 where the moving class wins, else 9."""
    moving = np.argmax(probs, axis=1) == MOVING
    return np.where(moving, MOVING_ID, STATIC_ID).astype(np.uint32)


def predict_sequence(model: MambaMOS, sequence, num_scans: int | None = None,
                     progress: bool = True) -> Iterator[tuple[int, np.ndarray]]:
    """``(frame, probs of the current scan)`` for every frame of ``sequence``."""
    num_scans = num_scans or model.config.num_scans
    if getattr(sequence, "poses", None) is None:
        from staticmap.errors import DataError

        raise DataError(getattr(sequence, "path", "?"), "sequence has no poses; MambaMOS needs them")
    for frame in tqdm(range(len(sequence)), desc="predicting", unit="scan", disable=not progress):
        scans = read_window(sequence, frame, num_scans)
        yield frame, predict_window(model, scans)[0]


def write_predictions(model: MambaMOS, sequence, out: str | Path, progress: bool = True) -> Path:
    """``out/predictions/NNNNNN.label`` (9 static, 251 moving) and ``out/probabilities/NNNNNN.npy``
    (float32 moving probability per point) for every scan; each file is written atomically."""
    from staticmap.atomic import atomic_path
    from staticmap.datasets.kitti_io import write_label

    out = Path(out)
    (out / "predictions").mkdir(parents=True, exist_ok=True)
    (out / "probabilities").mkdir(parents=True, exist_ok=True)
    for frame, probs in predict_sequence(model, sequence, progress=progress):
        write_label(out / "predictions" / f"{frame:06d}.label", to_semantic_kitti(probs))
        with atomic_path(out / "probabilities" / f"{frame:06d}.npy") as tmp:
            with open(tmp, "wb") as handle:
                np.save(handle, moving_probability(probs).astype(np.float32))
    log.info("wrote %d predictions to %s", len(sequence), out)
    return out
