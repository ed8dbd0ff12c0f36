"""Map-cleaning scores exactly as the DynamicMap benchmark computes them.

Every ground-truth point is scored by its nearest output point: farther than 0.05 m means the
point was removed. SA = static kept / static, DA = dynamic removed / dynamic (in %),
AA = sqrt(SA * DA), HA = 2 SA DA / (SA + DA). Ghosts before = dynamic ground-truth points
(all of them are in a raw map), ghosts after = dynamic ground-truth points kept.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Iterable

import numpy as np

TOLERANCE = 0.05  # metres, the benchmark's min_dis


@dataclass
class GhostScores:
    static_points: int  # N_s, ground-truth static points
    dynamic_points: int  # N_d
    static_kept: int
    dynamic_removed: int

    @property
    def SA(self) -> float:
        return 100.0 * self.static_kept / self.static_points if self.static_points else 100.0

    @property
    def DA(self) -> float:
        return 100.0 * self.dynamic_removed / self.dynamic_points if self.dynamic_points else 100.0

    @property
    def AA(self) -> float:
        return float(np.sqrt(self.SA * self.DA))

    @property
    def HA(self) -> float:
        total = self.SA + self.DA
        return 2.0 * self.SA * self.DA / total if total else 0.0

    @property
    def ghosts_before(self) -> int:
        return self.dynamic_points

    @property
    def ghosts_after(self) -> int:
        return self.dynamic_points - self.dynamic_removed

    def as_dict(self) -> dict:
        scores = {name: round(getattr(self, name), 4) for name in ("SA", "DA", "AA", "HA")}
        return {
            **asdict(self),
            **scores,
            "ghosts_before": self.ghosts_before,
            "ghosts_after": self.ghosts_after,
        }


def score_map(
    output_points: np.ndarray,
    gt_chunks: Iterable[tuple[np.ndarray, np.ndarray]],
    tolerance: float = TOLERANCE,
    workers: int = 1,
) -> GhostScores:
    """Score an output map against ground truth given as chunks of (points, dynamic flags);
    ``workers`` threads query the k-d tree (-1: every core; the result does not change)."""
    return score_maps({"map": output_points}, gt_chunks, None, tolerance, workers)["map"]


def score_maps(
    maps: dict[str, np.ndarray],
    gt_chunks: Iterable[tuple[np.ndarray, np.ndarray]],
    reference: str | None = None,
    tolerance: float = TOLERANCE,
    workers: int = 1,
) -> dict[str, GhostScores]:
    """``score_map`` of several maps in one pass over the ground truth. With ``reference`` (the
    name of the raw map) only the ground-truth points that map holds are scored, for every map:
    a point the raw map's voxel thinning left out was never there to keep or remove, so the raw
    map scores SA 100 and DA 0 exactly and the others are scored on the same points."""
    trees = {name: _tree(points) for name, points in maps.items()}
    counts = {name: np.zeros(4, np.int64) for name in maps}  # N_s, N_d, static kept, dyn. removed
    for points, dynamic in gt_chunks:
        points, dynamic = np.asarray(points, np.float64), np.asarray(dynamic, bool)
        removed = {name: _removed(tree, points, tolerance, workers) for name, tree in trees.items()}
        scored = ~removed[reference] if reference is not None else np.ones(len(points), bool)
        for name, gone in removed.items():
            counts[name] += [
                (scored & ~dynamic).sum(),
                (scored & dynamic).sum(),
                (scored & ~dynamic & ~gone).sum(),
                (scored & dynamic & gone).sum(),
            ]
    return {name: GhostScores(*(int(c) for c in total)) for name, total in counts.items()}


def _tree(points: np.ndarray):
    from scipy.spatial import cKDTree

    return cKDTree(np.asarray(points, np.float64)) if len(points) else None


def _removed(tree, points: np.ndarray, tolerance: float, workers: int) -> np.ndarray:
    """Which ground-truth points have no map point within ``tolerance``."""
    if tree is None:
        return np.ones(len(points), bool)
    distance, _ = tree.query(points, k=1, distance_upper_bound=tolerance * 1.5, workers=workers)
    return distance > tolerance


def ground_truth_chunks(sequence, poses: np.ndarray):
    """(world points, dynamic flags) of every labelled scan of a sequence, with ``poses``.

    Scans without labels (labels on some frames only) are left out of the scoring."""
    from mambamos.labels import is_moving
    from staticmap.scan import world_scans

    for scan, world in world_scans(sequence, poses):
        if scan.labels is not None:
            yield world, is_moving(scan.labels)
