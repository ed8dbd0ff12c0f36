"""Moving-object prediction with a trained MambaMOS (the API the map integrator calls).

``predict_window(model, scans, poses)`` takes a window of scans, ``scans[0]`` the current one and
``scans[i]`` its i-th predecessor, with sensor-to-world poses (or each scan's own ``pose``), and
returns for **every scan of the window** the per-point class probabilities (n_i, 4) over
(unlabeled, static, movable, moving); ``moving_probability`` is column 3. The window is voxelized
at the model's grid size (first point of each voxel) and every raw point takes the prediction of
its voxel. ``predict_frames`` runs the official protocol: each frame is the current scan of the
window of itself and its F-1 predecessors (clamped at the start of the sequence).
"""

from __future__ import annotations

from typing import Iterator
from typing import Sequence as Seq

import numpy as np
import torch
from tqdm import tqdm

from mambamos.data import representative_mode, scans_to_current_frame, window_to_point
from mambamos.labels import MOS_MOVING, MOVING_ID, STATIC_ID
from mambamos.model import MambaMOS


def _device(model: MambaMOS) -> torch.device:
    return next(model.parameters()).device


@torch.inference_mode()
def predict_window(
    model: MambaMOS, scans: Seq, poses: Seq[np.ndarray] | None = None, seed: int = 0
) -> list[np.ndarray]:
    """Class probabilities (n_i, 4) of every point of every scan of the window."""
    probs, inverse, sizes = _voxel_probabilities(model, scans, poses, seed)
    per_point = probs.index_select(0, inverse).numpy()
    return [per_point[sizes[i] : sizes[i + 1]] for i in range(len(sizes) - 1)]


@torch.inference_mode()
def predict_window_moving(
    model: MambaMOS, scans: Seq, poses: Seq[np.ndarray] | None = None, seed: int = 0
) -> list[np.ndarray]:
    """``moving_probability`` of ``predict_window``'s probabilities, float32 (n_i,) per scan, the
    same values: only the moving column is gathered for the ~1 M points of a window (the
    labeler's case; a (N, 4) gather cost 6-12 ms of CPU a KITTI-360 window)."""
    probs, inverse, sizes = _voxel_probabilities(model, scans, poses, seed)
    per_point = probs[:, MOS_MOVING].contiguous().index_select(0, inverse).numpy()
    return [per_point[sizes[i] : sizes[i + 1]] for i in range(len(sizes) - 1)]


def _voxel_probabilities(
    model: MambaMOS, scans: Seq, poses: Seq[np.ndarray] | None, seed: int
) -> tuple[torch.Tensor, torch.Tensor, np.ndarray]:
    """(V, 4) class probabilities of the window's voxels on the CPU, every point's voxel
    (sum of scan sizes,) and the scans' offsets into it."""
    if not scans:
        raise ValueError("a window needs at least one scan")
    model.eval()
    points = scans_to_current_frame(scans, poses)
    intensities = [scan.intensity for scan in scans]
    # Random voxel representatives, as in training: taking the first point of each voxel would
    # give every voxel the current scan touches tn = 0, a pattern training only shows for
    # surfaces no earlier scan saw (moving objects), and parked cars would come out moving.
    # Keyframes take a random scan's point (representative_mode). A fixed seed keeps the
    # prediction deterministic.
    generator = torch.Generator().manual_seed(seed)
    point, inverse = window_to_point(
        points,
        intensities,
        grid_size=model.config.grid_size,
        num_scans=model.config.num_scans,
        generator=generator,
        mode=representative_mode(scans),
    )
    logits = model(point.to(_device(model)))
    probs = torch.softmax(logits.float(), dim=1).cpu()
    return probs, inverse, np.cumsum([0] + [len(p) for p in points])


def moving_probability(probs: np.ndarray) -> np.ndarray:
    return np.asarray(probs)[:, MOS_MOVING]


def to_semantic_kitti(probs: np.ndarray) -> np.ndarray:
    """uint32 labels: 251 where the moving class wins, else 9."""
    moving = np.argmax(probs, axis=1) == MOS_MOVING
    return np.where(moving, MOVING_ID, STATIC_ID).astype(np.uint32)


def predict_frames(
    model: MambaMOS,
    sequence,
    poses: np.ndarray,
    num_scans: int | None = None,
    progress: bool = True,
    gate=None,
) -> Iterator[tuple[int, np.ndarray]]:
    """``(frame, probs of the current scan)`` for every frame of ``sequence``, with ``poses``
    (N, 4, 4) placing each window in its current frame (``mambamos.frontend.predict_sequence``
    estimates them for a sequence that has none). ``gate``: a
    ``mambamos.inference.visibility.VisibilityGate`` the probabilities pass (None: the
    network's own)."""
    from mambamos.data import window_frames

    num_scans = num_scans or model.config.num_scans
    for frame in tqdm(range(len(sequence)), desc="predicting", unit="scan", disable=not progress):
        frames = window_frames(frame, num_scans)
        scans = [sequence[i] for i in frames]
        window_poses = [poses[i] for i in frames]
        probs = predict_window(model, scans, window_poses)[0]
        yield frame, probs if gate is None else gate.gate(probs, scans, window_poses)
