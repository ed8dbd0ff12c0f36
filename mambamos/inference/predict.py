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
from typing import Iterator
from typing import Sequence as Seq

import numpy as np
import torch
from tqdm import tqdm

from mambamos.data import scans_to_current_frame, window_to_point
from mambamos.model import MambaMOS
from staticmap.labels import MOS_MOVING, MOVING_ID, STATIC_ID

log = logging.getLogger(__name__)


def _device(model: MambaMOS) -> torch.device:
    return next(model.parameters()).device


@torch.inference_mode()
def predict_window(model: MambaMOS, scans: Seq, poses: Seq[np.ndarray] | None = None,
                   seed: int = 0) -> list[np.ndarray]:
    """Class probabilities (n_i, 4) of every point of every scan of the window."""
    probs, inverse, sizes = _voxel_probabilities(model, scans, poses, seed)
    per_point = probs.index_select(0, inverse).numpy()
    return [per_point[sizes[i]:sizes[i + 1]] for i in range(len(sizes) - 1)]


@torch.inference_mode()
def predict_window_moving(model: MambaMOS, scans: Seq, poses: Seq[np.ndarray] | None = None,
                          seed: int = 0) -> list[np.ndarray]:
    """``moving_probability`` of ``predict_window``'s probabilities, float32 (n_i,) per scan, the
    same values: only the moving column is gathered for the ~1 M points of a window (the
    labeler's case; a (N, 4) gather cost 6-12 ms of CPU a KITTI-360 window)."""
    probs, inverse, sizes = _voxel_probabilities(model, scans, poses, seed)
    per_point = probs[:, MOS_MOVING].contiguous().index_select(0, inverse).numpy()
    return [per_point[sizes[i]:sizes[i + 1]] for i in range(len(sizes) - 1)]


def _voxel_probabilities(model: MambaMOS, scans: Seq, poses: Seq[np.ndarray] | None,
                         seed: int) -> tuple[torch.Tensor, torch.Tensor, np.ndarray]:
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
    # A fixed seed keeps the prediction deterministic.
    generator = torch.Generator().manual_seed(seed)
    point, inverse = window_to_point(points, intensities, grid_size=model.config.grid_size,
                                     num_scans=model.config.num_scans, generator=generator,
                                     mode="random")
    logits = model(point.to(_device(model)))
    probs = torch.softmax(logits.float(), dim=1).cpu()
    return probs, inverse, np.cumsum([0] + [len(p) for p in points])


def moving_probability(probs: np.ndarray) -> np.ndarray:
    return np.asarray(probs)[:, MOS_MOVING]


def to_semantic_kitti(probs: np.ndarray) -> np.ndarray:
    """uint32 labels: 251 where the moving class wins, else 9."""
    moving = np.argmax(probs, axis=1) == MOS_MOVING
    return np.where(moving, MOVING_ID, STATIC_ID).astype(np.uint32)


def window_poses(sequence, poses: np.ndarray | None = None, progress: bool = True) -> np.ndarray:
    """Poses (N, 4, 4) that put each window in its current frame: ``poses`` when given, else the
    sequence's own, else KISS-ICP odometry estimated as ``staticmap build`` does for its MOS
    windows (locally consistent, no loop closures: the windows only span F scans)."""
    from staticmap.errors import DataError

    path = getattr(sequence, "path", None)
    if poses is None:
        poses = getattr(sequence, "poses", None)
    if poses is None:
        from staticmap.poses.pipeline import PosesConfig, estimate_poses

        log.info("%s: no poses; estimating them with KISS-ICP odometry", path)
        result = estimate_poses(sequence, PosesConfig(detect_loops=False), progress=progress)
        poses = result.odometry.poses
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape != (len(sequence), 4, 4):
        raise DataError(path, f"{len(poses)} poses for {len(sequence)} scans")
    return poses


def predict_sequence(model: MambaMOS, sequence, num_scans: int | None = None,
                     progress: bool = True, poses: np.ndarray | None = None
                     ) -> Iterator[tuple[int, np.ndarray]]:
    """``(frame, probs of the current scan)`` for every frame of ``sequence``.

    ``poses`` (N, 4, 4) default to the sequence's, else they are estimated (``window_poses``).
    """
    from mambamos.data import window_frames

    num_scans = num_scans or model.config.num_scans
    poses = window_poses(sequence, poses, progress)
    for frame in tqdm(range(len(sequence)), desc="predicting", unit="scan", disable=not progress):
        frames = window_frames(frame, num_scans)
        scans = [sequence[i] for i in frames]
        yield frame, predict_window(model, scans, [poses[i] for i in frames])[0]


def write_predictions(model: MambaMOS, sequence, out: str | Path, progress: bool = True,
                      poses: np.ndarray | None = None) -> Path:
    """``out/predictions/NNNNNN.label`` (9 static, 251 moving) and ``out/probabilities/NNNNNN.npy``
    (float32 moving probability per point) for every scan; each file is written atomically.
    Both have one entry per point of the input scan: points the reader dropped (NaN/inf) get
    label 0 (unlabeled) and probability NaN. A run that fails leaves ``out`` as it found it
    (removed if the run created it)."""
    from staticmap.atomic import atomic_path, removed_on_failure
    from staticmap.io.kitti import write_label
    from staticmap.scan import per_input_point

    out = Path(out)
    recorded = _RecordsKept(sequence)
    with removed_on_failure(out):
        for frame, probs in predict_sequence(model, recorded, progress=progress, poses=poses):
            if frame == 0:  # folders appear with the first prediction, not before the poses
                (out / "predictions").mkdir(parents=True, exist_ok=True)
                (out / "probabilities").mkdir(parents=True, exist_ok=True)
            kept = recorded.kept.get(frame)
            labels = per_input_point(to_semantic_kitti(probs), kept, 0)
            moving = per_input_point(moving_probability(probs).astype(np.float32), kept, np.nan)
            write_label(out / "predictions" / f"{frame:06d}.label", labels)
            with atomic_path(out / "probabilities" / f"{frame:06d}.npy") as tmp:
                with open(tmp, "wb") as handle:
                    np.save(handle, moving)
    log.info("wrote %d predictions to %s", len(sequence), out)
    return out


class _RecordsKept:
    """The sequence, recording the ``kept`` mask of the last scans read (by position).

    Only the last ``KEEP`` reads are remembered: a window is far shorter, and a pass over the
    whole sequence (pose estimation) must not hold every scan's mask."""

    KEEP = 64

    def __init__(self, sequence):
        self._sequence = sequence
        self.kept: dict[int, np.ndarray | None] = {}

    def __getattr__(self, name):
        return getattr(self._sequence, name)

    def __len__(self) -> int:
        return len(self._sequence)

    def __getitem__(self, index: int):
        scan = self._sequence[index]
        position = int(index) % len(self._sequence)
        self.kept.pop(position, None)  # re-inserted as the newest
        self.kept[position] = scan.kept
        if len(self.kept) > self.KEEP:
            del self.kept[next(iter(self.kept))]
        return scan

    def __iter__(self):
        for index in range(len(self)):
            yield self[index]
