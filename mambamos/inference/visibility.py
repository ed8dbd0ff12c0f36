"""The visibility gate: a flag of the network stands only where the window's rays show motion.

Points alone cannot tell "never seen before" from "moved here": a static surface that only the
current scan sees (a barrier beside the car, background a mover uncovers) looks to the network
like the leading edge of a mover, and on real nuScenes scans it flagged 3 % of the static points
so. The rays of the window's other scans can tell: where a mover is now, an other scan's ray
passed through (the place was seen free), or where it was, this scan's rays now pass (its old
place is vacated). A static surface has neither. The gate groups the flagged points of a scan
into clusters and keeps a cluster's flags when enough of its points were seen free by an other
scan or enough older points near it are vacated; the flags of the other clusters go to static.

A point counts as seen free by scan s when every return of s in the range-image pixels around
its direction (the pixel and its eight neighbours: a grazing ray past an edge is no evidence)
lies beyond it by ``margin + margin_per_m * range``. The image's rows are the sensor's beam
spacing, read from the scan's elevation histogram.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence as Seq

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from mambamos.labels import MOS_MOVING, MOS_STATIC


@dataclass(frozen=True)
class GateConfig:
    azimuth_deg: float = 0.4  # range-image column width
    margin: float = 0.5  # m beyond the point a return must lie for its ray to pass through it
    margin_per_m: float = 0.03  # ... plus this share of the point's range
    cluster_radius: float = 0.5  # m: flagged points closer than this are one object
    share: float = 0.2  # of a cluster's points with evidence (seen free, or vacated near it)
    min_points: int = 1  # at least this many points of evidence
    vacated_radius: float = 1.0  # m: older points this near a cluster can be its old place
    row_reach: float = 1.0  # m: the rows above and below count while they are this near


def beam_spacing(points: np.ndarray) -> float:
    """Elevation between the sensor's beams (radians): the median gap between the runs of the
    scan's elevation histogram (0.05 deg bins); 1.4 deg when the scan shows no beams."""
    distance = np.linalg.norm(points, axis=1)
    ahead = distance > 2.0
    elevation = np.degrees(np.arcsin(points[ahead, 2] / distance[ahead]))
    counts, edges = np.histogram(elevation, bins=np.arange(-45.0, 45.0, 0.05))
    filled = counts > max(2, 0.002 * len(elevation))
    steps = np.diff(np.concatenate([[0], filled.astype(np.int8), [0]]))
    centres = (edges[np.flatnonzero(steps == 1)] + edges[np.flatnonzero(steps == -1)]) / 2
    gap = float(np.median(np.diff(centres))) if len(centres) > 2 else 1.4
    return np.radians(min(max(gap, 0.1), 5.0))


class RangeImage:
    """The nearest return of a scan per (elevation, azimuth) pixel, in its sensor frame."""

    LOWEST = np.radians(-45.0)

    def __init__(self, points: np.ndarray, azimuth_deg: float = 0.4):
        self.row_height = beam_spacing(points)
        self.column_width = np.radians(azimuth_deg)
        self.rows = int(np.radians(90.0) / self.row_height) + 1
        self.columns = int(2 * np.pi / self.column_width) + 1
        distance, row, column = self._pixels(points)
        image = np.full(self.rows * self.columns, np.inf)
        inside = (row >= 0) & (row < self.rows)
        pixel, distance = row[inside] * self.columns + column[inside], distance[inside]
        order = np.lexsort((distance, pixel))  # by pixel, nearest first
        first = np.ones(len(order), bool)
        first[1:] = pixel[order][1:] != pixel[order][:-1]
        image[pixel[order][first]] = distance[order][first]
        self.image = image.reshape(self.rows, self.columns)

    def _pixels(self, points: np.ndarray):
        distance = np.linalg.norm(points, axis=1)
        elevation = np.arcsin(np.clip(points[:, 2] / np.maximum(distance, 1e-9), -1.0, 1.0))
        azimuth = np.arctan2(points[:, 1], points[:, 0])
        row = np.floor((elevation - self.LOWEST) / self.row_height).astype(np.int64)
        column = ((azimuth + np.pi) / self.column_width).astype(np.int64) % self.columns
        return distance, row, column

    def sees_through(
        self, points: np.ndarray, margin: float, margin_per_m: float, row_reach: float = 1.0
    ) -> np.ndarray:
        """Which ``points`` (this scan's sensor frame) its rays passed: every return in the 3x3
        pixels around them lies beyond by the margin, and at least one return is there. The
        rows above and below count only where they pass within ``row_reach`` metres of the
        point (far away a sparse sensor's next beam is another object's)."""
        distance, row, column = self._pixels(points)
        inside = (row >= 1) & (row < self.rows - 1)
        row = np.where(inside, row, 1)
        limit = distance + margin + margin_per_m * distance
        near_rows = distance * self.row_height <= row_reach
        beyond, seen = inside.copy(), np.zeros(len(points), bool)
        for row_step in (-1, 0, 1):
            for column_step in (-1, 0, 1):
                nearest = self.image[row + row_step, (column + column_step) % self.columns]
                if row_step:
                    nearest = np.where(near_rows, nearest, np.inf)
                returned = np.isfinite(nearest)
                seen |= returned
                beyond &= ~returned | (nearest > limit)
        return beyond & seen


def _in_frame(world: np.ndarray, pose: np.ndarray) -> np.ndarray:
    inverse = np.linalg.inv(pose)
    return world @ inverse[:3, :3].T + inverse[:3, 3]


def _to_world(points: np.ndarray, pose: np.ndarray) -> np.ndarray:
    return points @ pose[:3, :3].T + pose[:3, 3]


class VisibilityGate:
    """``gate(probs, scans, poses)``: the probabilities of ``scans[0]`` with the moving mass of
    clusters without evidence moved to static. Range images are kept for the last scans seen
    (a sequence's windows share 7 of their 8 scans), by scan index and a fingerprint."""

    def __init__(self, config: GateConfig | None = None, cache: int = 16):
        self.config = config or GateConfig()
        self._images: dict[tuple, RangeImage] = {}
        self._worlds: dict[tuple, np.ndarray] = {}
        self._cache = cache

    def _image(self, scan) -> RangeImage:
        points = np.asarray(scan.points, np.float64)
        key = _key(scan)  # a sum over the scan's points: once a call
        if key is None:  # a scan without an index (or points) is not kept
            return RangeImage(points, self.config.azimuth_deg)
        image = self._images.get(key)
        if image is None:
            image = RangeImage(points, self.config.azimuth_deg)
            self._images[key] = image
            while len(self._images) > self._cache:
                self._images.pop(next(iter(self._images)))
        return image

    def gate(self, probs: np.ndarray, scans: Seq, poses: Seq[np.ndarray]) -> np.ndarray:
        vetoed = self.vetoed(np.argmax(probs, axis=1) == MOS_MOVING, scans, poses)
        if not len(vetoed):
            return probs
        gated = probs.copy()
        gated[vetoed, MOS_STATIC] += gated[vetoed, MOS_MOVING]
        gated[vetoed, MOS_MOVING] = 0.0
        return gated

    def gate_window(
        self, moving: Seq[np.ndarray], scans: Seq, poses: Seq[np.ndarray], threshold: float = 0.5
    ) -> list[np.ndarray]:
        """Moving probabilities of every scan of a window (the labeler's), each gated against
        the window's other scans: a vetoed point's probability becomes 0.5, no evidence either
        way, so that the windows' fusion takes it from the others."""
        gated = []
        for k, probability in enumerate(moving):
            order = [k] + [j for j in range(len(scans)) if j != k]
            vetoed = self.vetoed(
                probability > threshold, [scans[j] for j in order], [poses[j] for j in order]
            )
            if len(vetoed):
                probability = probability.copy()
                probability[vetoed] = 0.5
            gated.append(probability)
        return gated

    def vetoed(self, flagged: np.ndarray, scans: Seq, poses: Seq[np.ndarray]) -> np.ndarray:
        """Indices of ``scans[0]``'s flagged points (a boolean mask) whose cluster has no
        evidence of motion in the other scans."""
        flagged = np.flatnonzero(flagged)
        current = scans[0]
        others = [k for k in range(1, len(scans)) if _index(scans[k]) != _index(current)]
        if not len(flagged) or not others:  # nothing flagged, or no other scan to ask
            return flagged[:0]
        kept = self.kept(np.asarray(current.points, np.float64)[flagged], scans, poses, others)
        return flagged[~kept]

    def kept(self, points: np.ndarray, scans: Seq, poses: Seq[np.ndarray], others) -> np.ndarray:
        """Which flagged ``points`` (``scans[0]``'s sensor frame) belong to a cluster with
        evidence of motion."""
        config = self.config
        world = _to_world(points, poses[0])
        # clusters of the flagged points' 0.1 m cells (their first points): a car's 13,000
        # flagged points have 3.5 M pairs within 0.5 m, their cells far fewer
        cell, representative, inverse = np.unique(
            _keys(world, CLUSTER_CELL), return_index=True, return_inverse=True
        )
        tree = cKDTree(world[representative])
        pairs = tree.query_pairs(config.cluster_radius, output_type="ndarray")
        graph = coo_matrix(
            (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(len(cell), len(cell))
        )
        _, cell_cluster = connected_components(graph, directed=False)
        cluster = cell_cluster[inverse.ravel()]
        sizes = np.bincount(cluster)
        seen_free = np.zeros(len(world), bool)
        vacated = np.zeros(len(sizes))
        current_image = self._image(scans[0])
        near_cells = _dilated(world, config.vacated_radius)
        for k in others:
            image = self._image(scans[k])
            seen_free |= image.sees_through(
                _in_frame(world, poses[k]), config.margin, config.margin_per_m, config.row_reach
            )
            # the older scan's points near a cluster that this scan's rays now pass through
            older = self._world(scans[k], poses[k])
            older = older[np.isin(_keys(older, config.vacated_radius), near_cells)]
            if not len(older):
                continue
            distance, nearest = tree.query(older, distance_upper_bound=config.vacated_radius)
            near = np.isfinite(distance)
            through = current_image.sees_through(
                _in_frame(older[near], poses[0]),
                config.margin,
                config.margin_per_m,
                config.row_reach,
            )
            vacated += np.bincount(cell_cluster[nearest[near][through]], minlength=len(sizes))
        needed = np.maximum(config.min_points, config.share * sizes)
        free = np.bincount(cluster, weights=seen_free, minlength=len(sizes))
        return ((free >= needed) | (vacated >= needed))[cluster]

    def _world(self, scan, pose: np.ndarray) -> np.ndarray:
        """The scan's points in the world frame, kept beside its range image."""
        key = (_key(scan), pose.tobytes())
        world = self._worlds.get(key)
        if world is None:
            world = _to_world(np.asarray(scan.points, np.float64), pose)
            if key[0] is not None:
                self._worlds[key] = world
                while len(self._worlds) > self._cache:
                    self._worlds.pop(next(iter(self._worlds)))
        return world


CLUSTER_CELL = 0.1  # m


def _keys(points: np.ndarray, cell: float) -> np.ndarray:
    """One int64 per ``cell``-metre cube (21 bits an axis, +-100 km at 0.1 m)."""
    index = np.floor(points / cell).astype(np.int64) + (1 << 20)
    return (index[:, 0] << 42) | (index[:, 1] << 21) | index[:, 2]


def _dilated(points: np.ndarray, cell: float) -> np.ndarray:
    """Keys of the ``cell``-metre cubes of ``points`` and their 26 neighbours: every place
    within ``cell`` of a point lies in one of them."""
    index = np.unique(np.floor(points / cell).astype(np.int64), axis=0)
    steps = np.stack(np.meshgrid(*[np.arange(-1, 2)] * 3, indexing="ij"), -1).reshape(-1, 3)
    around = (index[:, None, :] + steps[None]).reshape(-1, 3)
    return np.unique(_keys((around + 0.5) * cell, cell))


def _key(scan) -> tuple | None:
    """A scan's index and a fingerprint of its points (another sequence's scan of that index,
    a gate reused, is not taken for this one); None without an index or points."""
    index = getattr(scan, "index", None)
    points = scan.points
    if index is None or not len(points):
        return None
    return (int(index), len(points), float(np.asarray(points, np.float64).sum()))


def _index(scan) -> int:
    return id(scan) if getattr(scan, "index", None) is None else int(scan.index)
