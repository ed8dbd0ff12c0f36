"""The network on staticmap's sequences: poses estimated for a sequence that has none,
predictions written scan by scan, a labelled sequence scored.

A front end, as the command line and training are: the only modules of the network's package
that read through staticmap (its readers, odometry, sensor-frame crop and label writer), always
lazily, so the network itself (model, ops, inference, checkpoint, weights) imports nothing of
staticmap.
"""

from __future__ import annotations

import logging
from contextlib import closing
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

import numpy as np

from mambamos.errors import DataError
from mambamos.files.atomic import atomic_path, removed_on_failure
from mambamos.inference.predict import moving_probability, predict_frames, to_semantic_kitti

if TYPE_CHECKING:
    from mambamos.model import MambaMOS

log = logging.getLogger(__name__)


EGO_MODES = ("auto", "box", "off")


def sensor_cropped(sequence, ego: str | None = "auto"):
    """``sequence`` read through staticmap's sensor-frame crop, as ``staticmap build`` reads it
    (``staticmap.crop``): returns within 1 m dropped, and with ``ego`` "box" or "auto" the ego
    vehicle's roof box, with "auto" also the sensor-frame cells its own returns fill ("off":
    only the 1 m). A cropped point is ``Scan.kept`` False, so predictions give it label 0 and
    training never sees it. ``ego=None``: the sequence as it is."""
    if ego is None:
        return sequence
    if ego not in EGO_MODES:
        raise ValueError(f"ego must be one of {EGO_MODES} or None, not {ego!r}")
    from staticmap.crop.ego import cropped_view
    from staticmap.crop.view import CropConfig

    return cropped_view(sequence, CropConfig(ego=ego))


def window_poses(sequence, poses: np.ndarray | None = None, progress: bool = True) -> np.ndarray:
    """Poses (N, 4, 4) that put each window in its current frame: ``poses`` when given, else the
    sequence's own, else KISS-ICP odometry estimated as ``staticmap build`` does for its MOS
    windows (locally consistent, no loop closures: the windows only span F scans)."""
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


def predict_sequence(
    model,
    sequence,
    num_scans: int | None = None,
    progress: bool = True,
    poses: np.ndarray | None = None,
    gate: bool = True,
) -> Iterator[tuple[int, np.ndarray]]:
    """``(frame, probs of the current scan)`` for every frame of ``sequence``, the official
    protocol; ``poses`` (N, 4, 4) default to the sequence's, else they are estimated
    (``window_poses``). ``gate``: the flags pass the visibility gate
    (``mambamos.inference.visibility``); False: the network's own."""
    from mambamos.inference.visibility import VisibilityGate

    poses = window_poses(sequence, poses, progress)
    visibility = VisibilityGate() if gate else None
    yield from predict_frames(model, sequence, poses, num_scans, progress, visibility)


def write_predictions(
    model: MambaMOS,
    sequence,
    out: str | Path,
    progress: bool = True,
    poses: np.ndarray | None = None,
    gate: bool = True,
) -> Path:
    """``out/predictions/NNNNNN.label`` (9 static, 251 moving) and ``out/probabilities/NNNNNN.npy``
    (float32 moving probability per point) for every scan; each file is written atomically.
    Both have one entry per point of the input scan: points the reader dropped (NaN/inf) or
    the crop did (``sensor_cropped``) get label 0 (unlabeled) and probability NaN. A run that
    fails leaves ``out`` as it found it (removed if the run created it)."""
    from staticmap.io.kitti import write_label
    from staticmap.scan import per_input_point

    out = Path(out)
    recorded = _RecordsKept(sequence)
    with removed_on_failure(out):
        # closed on failure before the error is reported: its progress bar ends above it
        predictions = predict_sequence(model, recorded, progress=progress, poses=poses, gate=gate)
        with closing(predictions):
            for frame, probs in predictions:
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


def evaluate_sequence(
    model, sequence, progress: bool = True, max_frames: int | None = None, gate: bool = True
) -> dict:
    """The official protocol over one labelled sequence (every frame, or the first ``max_frames``),
    after the visibility gate unless ``gate`` is False (as ``predict_sequence``)."""
    if not sequence.has_labels:
        raise DataError(
            getattr(sequence, "path", "?"), "sequence has no labels to evaluate against"
        )
    from mambamos.inference.evaluate import MOSEvaluator

    evaluator = MOSEvaluator()
    unlabelled = 0
    for frame, probs in predict_sequence(model, sequence, progress=progress, gate=gate):
        if max_frames is not None and frame >= max_frames:
            break
        scan = sequence[frame]
        if scan.labels is None:  # labels on some frames only: score the labelled ones
            unlabelled += 1
            continue
        evaluator.add_labels(np.argmax(probs, axis=1), scan.labels, scan.points)
    result = evaluator.result()
    result["unlabelled_frames"] = unlabelled
    if unlabelled:
        log.info(
            "%s: scored %d labelled frames; %d frames have no labels",
            getattr(sequence, "path", "?"),
            evaluator.frames,
            unlabelled,
        )
    return result


def write_predictions_folder(
    weights, sequence, out: str | Path, poses, overwrite: bool, inputs: list, gate: bool = True
) -> None:
    """``write_predictions`` of ``weights`` into a work folder that becomes ``out`` when
    complete (staticmap's output policy: never an input, ``overwrite`` only over an earlier
    run)."""
    from mambamos.checkpoint import load_model
    from staticmap.output_folder import output_folder

    model = load_model(weights)
    with output_folder(out, overwrite=overwrite, inputs=inputs, command="predict") as work:
        write_predictions(model, sequence, work, poses=poses, gate=gate)
