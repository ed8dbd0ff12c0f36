"""Writer of the SemanticKITTI layout: velodyne/, labels/, poses.txt, calib.txt, times.txt."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np
from tqdm import tqdm

from staticmap.datasets.semantic_kitti import lidar_to_camera_poses
from staticmap.datasets.writing import OptionalColumn, scan_name
from staticmap.io import kitti
from staticmap.output_folder import output_folder
from staticmap.scan import Scan


def write_semantic_kitti(
    out_dir: str | Path,
    scans: Iterable[Scan],
    timestamps: Iterable[float] | None = None,
    calib_tr: np.ndarray | None = None,
    overwrite: bool = False,
    progress: bool = True,
    inputs: Iterable[str | Path | None] = (),
    extra_text: dict[str, str] | None = None,
) -> Path:
    """Write ``scans`` as one SemanticKITTI sequence folder and return its path.

    Scans go to velodyne/NNNNNN.bin (frames numbered in iteration order), labels to
    labels/NNNNNN.label for the scans that have them (some frames only is fine, as the reader
    accepts), LiDAR poses to poses.txt as camera poses
    (Tr @ T_lidar @ inv(Tr); equal to the LiDAR poses with the default identity ``calib_tr``),
    calib.txt (P0-P3 identity, Tr), and times.txt (``timestamps``, else each scan's timestamp).
    The folder is built under a temporary name and appears only when complete; an existing
    non-empty ``out_dir`` raises DataError unless ``overwrite`` (and then only over an earlier
    run, never over one of ``inputs``: see :mod:`staticmap.output_policy`). ``extra_text``
    ({name: text}) is written into the folder before it appears (``simulation.yaml``).
    """
    tr = np.eye(4) if calib_tr is None else np.asarray(calib_tr, dtype=np.float64).reshape(4, 4)
    given_times = None if timestamps is None else np.asarray(list(timestamps), dtype=np.float64)
    with output_folder(out_dir, overwrite=overwrite, inputs=inputs, command="sequence") as partial:
        (partial / "velodyne").mkdir()
        poses = OptionalColumn("poses")
        times = []
        for frame, scan in enumerate(
            tqdm(scans, desc="writing scans", unit="scan", disable=not progress)
        ):
            name = scan_name(frame)
            kitti.write_bin(partial / "velodyne" / f"{name}.bin", scan.points, scan.intensity)
            if scan.labels is not None:
                kitti.write_label(partial / "labels" / f"{name}.label", scan.labels)
            poses.add(frame, scan.pose)
            times.append(scan.timestamp)
        if given_times is not None:
            if len(given_times) != len(times):
                raise ValueError(f"{len(given_times)} timestamps for {len(times)} scans")
            times = given_times
        if poses.present:
            camera = lidar_to_camera_poses(np.stack(poses.values), tr)
            kitti.write_kitti_poses(partial / "poses.txt", camera)
        kitti.write_calib(partial / "calib.txt", tr)
        kitti.write_times(partial / "times.txt", np.asarray(times, dtype=np.float64))
        for name, text in (extra_text or {}).items():
            (partial / name).write_text(text, encoding="utf-8")
    return Path(out_dir)
