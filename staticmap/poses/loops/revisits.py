"""Ground truth for loop detection: which local maps revisit an earlier place, which were found.

A local map revisits an earlier one when the ego drove there again: the true paths of the two
maps' scans come within ``max_path_distance`` m (the same street in either lane or direction, or a
crossing; a parallel street one block away is no revisit, though an 80 m sensor sees the same
facades from it), placed by the ground-truth anchor poses the two share at least ``min_overlap``
of the smaller map's voxels (what the verification asks for), and they lie at least
``min_travel`` m of true path apart (nearer maps are neighbours, not a loop). A revisit
is found when a closure used by the graph joins the map to any earlier map with a relative pose
that agrees with the ground truth; a closure that does not agree is a false closure.

Agreement is judged in the ground plane (horizontal offset and heading), where a closure to the
wrong place shows: roll and pitch of a single anchor scan are not what a closure measures (it
aligns two local maps, so it inherits the attitude the odometry gave the anchor inside its map;
on the simulated towns' bumpy streets that is off by up to 3 degrees from the true attitude of
that one scan, for the odometry as much as for the closure).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from staticmap.poses.loops.verify import voxel_overlap


@dataclass
class RevisitScore:
    """Revisits (query map -> earlier maps it overlaps) and how the closures covered them."""

    revisits: dict[int, list[int]] = field(default_factory=dict)
    found: list[int] = field(default_factory=list)
    false_closures: list[tuple[int, int]] = field(default_factory=list)

    @property
    def recall(self) -> float:
        return len(self.found) / len(self.revisits) if self.revisits else 1.0

    @property
    def missed(self) -> list[int]:
        return sorted(set(self.revisits) - set(self.found))


def true_revisits(
    local_maps: list,
    truth: np.ndarray,
    min_overlap: float,
    voxel: float,
    min_travel: float,
    max_path_distance: float = 10.0,
    near: float = 40.0,
) -> dict[int, list[int]]:
    """Query map id -> earlier map ids it revisits, by ground-truth poses ``truth`` (N,4,4)."""
    path = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(truth[:, :3, 3], axis=0), axis=1))]
    revisits: dict[int, list[int]] = {}
    for q, query in enumerate(local_maps):
        for reference in local_maps[:q]:
            if path[query.anchor] - path[reference.anchor] < min_travel:
                continue
            if _path_gap(truth, query.scans, reference.scans) > max_path_distance:
                continue
            t_query_ref = np.linalg.inv(truth[query.anchor]) @ truth[reference.anchor]
            if np.linalg.norm(t_query_ref[:3, 3]) > near:
                continue
            moved = reference.points @ t_query_ref[:3, :3].T + t_query_ref[:3, 3]
            if voxel_overlap(moved, query.points, 2 * voxel) >= min_overlap:
                revisits.setdefault(query.id, []).append(reference.id)
    return revisits


def closure_error(closure, truth: np.ndarray) -> tuple[float, float]:
    """(horizontal m, heading deg) between a closure's relative pose and the ground truth's,
    in the target scan's frame."""
    expected = np.linalg.inv(truth[closure.target]) @ truth[closure.source]
    offset = closure.relative_pose[:2, 3] - expected[:2, 3]
    turn = np.angle(np.exp(1j * (_heading(closure.relative_pose) - _heading(expected))))
    return float(np.linalg.norm(offset)), float(np.degrees(abs(turn)))


def score_revisits(
    revisits: dict[int, list[int]],
    used: list,
    truth: np.ndarray,
    max_error_m: float = 1.0,
    max_error_deg: float = 2.0,
) -> RevisitScore:
    """Which revisits the used closures found, and which used closures are false."""
    score = RevisitScore(revisits=revisits)
    for closure in used:
        translation, rotation = closure_error(closure, truth)
        if translation > max_error_m or rotation > max_error_deg:
            score.false_closures.append(closure.maps)
        elif closure.maps[0] in revisits and closure.maps[0] not in score.found:
            score.found.append(closure.maps[0])
    return score


def _heading(pose: np.ndarray) -> float:
    return float(np.arctan2(pose[1, 0], pose[0, 0]))


def _path_gap(truth: np.ndarray, scans_a: tuple[int, int], scans_b: tuple[int, int]) -> float:
    """Closest distance between the true positions of two scan ranges (inclusive), m."""
    a = truth[scans_a[0] : scans_a[1] + 1, :3, 3]
    b = truth[scans_b[0] : scans_b[1] + 1, :3, 3]
    return float(np.min(np.linalg.norm(a[:, None] - b[None], axis=2)))
