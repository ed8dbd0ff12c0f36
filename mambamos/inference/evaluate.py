"""Evaluation by the official MOS protocol, plus the paper's Table 2 split by distance.

Every frame is predicted as the current scan of its window; only the current scan's points are
scored. Points labelled unlabeled (class 0) are ignored; a moving point predicted static or
movable is a false negative, a static or movable point predicted moving a false positive.
Counts are summed over all frames of the sequence (micro average), then
IoU = TP / (TP + FP + FN), recall = TP / (TP + FN), precision = TP / (TP + FP).
Distance bins use the range of each point from the sensor: < 20 m, 20-50 m, >= 50 m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from mambamos.labels import MOS_MOVING, mos_classes

DISTANCE_BINS = (("< 20 m", 0.0, 20.0), ("20-50 m", 20.0, 50.0), (">= 50 m", 50.0, np.inf))


@dataclass
class Counts:
    tp: int = 0
    fp: int = 0
    fn: int = 0
    points: int = 0  # scored (labelled) points

    def add(self, predicted_moving: np.ndarray, moving: np.ndarray) -> None:
        self.tp += int(np.sum(predicted_moving & moving))
        self.fp += int(np.sum(predicted_moving & ~moving))
        self.fn += int(np.sum(~predicted_moving & moving))
        self.points += int(len(moving))

    @staticmethod
    def _ratio(a: int, b: int) -> float | None:
        # None, not NaN, where a ratio is undefined (an empty distance bin): strict JSON (null).
        return a / b if b else None

    def scores(self) -> dict:
        return {
            "iou": self._ratio(self.tp, self.tp + self.fp + self.fn),
            "recall": self._ratio(self.tp, self.tp + self.fn),
            "precision": self._ratio(self.tp, self.tp + self.fp),
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "points": self.points,
        }


@dataclass
class MOSEvaluator:
    """Accumulates moving-object counts over frames: overall and per distance bin."""

    total: Counts = field(default_factory=Counts)
    by_distance: dict[str, Counts] = field(
        default_factory=lambda: {name: Counts() for name, _, _ in DISTANCE_BINS}
    )
    frames: int = 0

    def add(
        self, predicted_class: np.ndarray, target_class: np.ndarray, points: np.ndarray
    ) -> None:
        """One current scan: predicted and true 4-class ids, and its sensor-frame points."""
        predicted_class, target_class = np.asarray(predicted_class), np.asarray(target_class)
        if predicted_class.shape != target_class.shape:
            raise ValueError(f"{predicted_class.shape} predictions for {target_class.shape} labels")
        scored = target_class != 0
        predicted_moving = predicted_class[scored] == MOS_MOVING
        moving = target_class[scored] == MOS_MOVING
        self.total.add(predicted_moving, moving)
        distance = np.linalg.norm(np.asarray(points, np.float64)[scored], axis=1)
        for name, low, high in DISTANCE_BINS:
            inside = (distance >= low) & (distance < high)
            self.by_distance[name].add(predicted_moving[inside], moving[inside])
        self.frames += 1

    def add_labels(
        self, predicted_class: np.ndarray, labels: np.ndarray, points: np.ndarray
    ) -> None:
        """As ``add`` with raw SemanticKITTI labels as the truth."""
        self.add(predicted_class, mos_classes(labels), points)

    def result(self) -> dict:
        return {
            "frames": self.frames,
            "moving": self.total.scores(),
            "by_distance": {name: counts.scores() for name, counts in self.by_distance.items()},
        }


def _percent(value: float | None, width: int) -> str:
    return f"{'-':>{width}}" if value is None else f"{100 * value:>{width}.2f}"


def format_result(result: dict, title: str = "") -> str:
    """The moving IoU line and the distance table as plain text ('-' where undefined)."""
    moving = result["moving"]
    lines = [title] if title else []
    scored = f"over {result['frames']} current scans"
    if result.get("unlabelled_frames"):
        scored += f" ({result['unlabelled_frames']} frames without labels not scored)"
    lines.append(
        f"moving IoU {_percent(moving['iou'], 0).strip()} %  (recall "
        f"{_percent(moving['recall'], 0).strip()} %, precision "
        f"{_percent(moving['precision'], 0).strip()} %) {scored}"
    )
    lines.append(
        f"{'distance':<10}{'IoU %':>8}{'recall %':>10}{'precision %':>13}{'moving pts':>12}{'points':>10}"
    )
    for name, s in result["by_distance"].items():
        lines.append(
            f"{name:<10}{_percent(s['iou'], 8)}{_percent(s['recall'], 10)}"
            f"{_percent(s['precision'], 13)}{s['tp'] + s['fn']:>12d}{s['points']:>10d}"
        )
    return "\n".join(lines)
