"""A summary of a LiDAR sequence: format, scan and point counts, labels, poses.

``sequence_info(path)`` reads every scan once (with a progress bar) and returns a plain dict
that the ``staticmap info`` command prints as a table or as JSON.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from tqdm import tqdm

from mambamos.labels import is_moving, name, semantic
from staticmap.scan import Sequence


def label_histogram(counts: np.ndarray) -> list[dict]:
    """Rows (id, name, points, fraction of the points that carry labels) for the ids present."""
    total = int(counts.sum())
    return [
        {
            "id": int(i),
            "name": name(i),
            "points": int(counts[i]),
            "fraction": float(counts[i] / total),
        }
        for i in np.flatnonzero(counts)
    ]


def trajectory_length(poses: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(poses[:, :3, 3], axis=0), axis=1).sum())


def assumed_timestamps(seq: Sequence, timestamps: np.ndarray) -> bool:
    """Whether the reader found no scan times and assumed its default scan period (the
    readers with an optional ``times.txt``; bags and captures carry stamps)."""
    from staticmap.datasets.base import default_timestamps

    folder = Path(seq.path)
    return (
        folder.is_dir()
        and not (folder / "times.txt").exists()
        and np.array_equal(timestamps, default_timestamps(len(timestamps)))
    )


def sequence_info(
    source: Sequence | str | Path,
    sequence: str | None = None,
    progress: bool = True,
    topic: str | None = None,
) -> dict:
    """Summary of a sequence (or of the sequence at a path, see ``open_sequence``).

    ``moving_fraction`` is the share of moving points (classes 251-259) among the labelled
    points, those not 'unlabeled' (0) or 'outlier' (1); None without labels.
    """
    opened = None
    if isinstance(source, (str, Path)):
        from staticmap.datasets import open_sequence

        opened = Path(source).expanduser()
        source = open_sequence(source, sequence=sequence, topic=topic)
    seq = source
    sizes = np.zeros(len(seq), dtype=np.int64)
    counts = np.zeros(1 << 16, dtype=np.int64)
    moving = 0
    labelled_frames = 0
    timed_scans = 0
    for k, scan in enumerate(
        tqdm(seq, total=len(seq), desc="reading scans", unit="scan", disable=not progress)
    ):
        sizes[k] = len(scan)
        timed_scans += scan.times is not None
        if scan.labels is not None:
            labelled_frames += 1
            counts += np.bincount(semantic(scan.labels), minlength=1 << 16)
            moving += int(is_moving(scan.labels).sum())
    labelled = int(counts[2:].sum())
    # The path the user opened; the reader's own path where it differs (a velodyne/ folder
    # is read as its KITTI sequence, whose labels and poses lie beside it).
    info = {
        "path": str(opened if opened is not None and sequence is None else seq.path),
        "read_as": str(seq.path),
        "format": seq.format,
        "scans": len(seq),
        "points": int(sizes.sum()),
        "points_per_scan": {
            "min": int(sizes.min()),
            "mean": float(sizes.mean()),
            "max": int(sizes.max()),
        },
        "has_labels": bool(seq.has_labels),
        "labelled_frames": labelled_frames,
        "has_poses": seq.poses is not None,
        "scans_with_point_times": int(timed_scans),
        "trajectory_length_m": None if seq.poses is None else trajectory_length(seq.poses),
        "labels": label_histogram(counts) if counts.any() else [],
        "labelled_points": labelled,
        "moving_points": moving,
        "moving_fraction": moving / labelled if labelled else None,
    }
    describe = getattr(seq, "describe", None)
    if callable(describe):  # reader-specific facts: a bag's topics and fields
        info.update(describe())
    timestamps = getattr(seq, "timestamps", None)
    if timestamps is not None and len(timestamps):
        info["duration_s"] = float(timestamps[-1] - timestamps[0])
        info["timestamps_assumed"] = assumed_timestamps(seq, timestamps)
    if getattr(seq, "has_ground_truth", False):
        points, dynamic = seq.ground_truth_map()
        info["ground_truth_map"] = {
            "points": int(len(points)),
            "dynamic_points": int(dynamic.sum()),
            "dynamic_fraction": float(dynamic.mean()) if len(dynamic) else None,
        }
    return info
