"""Writer of a folder of per-scan files (ply, pcd, bin or npy) with poses.txt and times.txt."""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

import numpy as np
from tqdm import tqdm

from mambamos.files.atomic import atomic_open
from staticmap.datasets.writing import OptionalColumn, scan_name
from staticmap.io import kitti
from staticmap.io.pcd import write_pcd
from staticmap.io.ply import write_ply
from staticmap.output_folder import output_folder
from staticmap.scan import Scan

FOLDER_FORMATS = ("ply", "pcd", "bin", "npy")


def scan_columns(scan: Scan) -> dict[str, np.ndarray]:
    """The columns a PLY or PCD scan stores: x, y, z and whichever of intensity/label/time exist."""
    columns = {axis: scan.points[:, k] for k, axis in enumerate("xyz")}
    for name, value in (
        ("intensity", scan.intensity),
        ("label", scan.labels),
        ("time", scan.times),
    ):
        if value is not None:
            columns[name] = value
    return columns


def write_scan_file(path: Path, scan: Scan, fmt: str) -> None:
    if fmt == "ply":
        write_ply(path, scan_columns(scan))
    elif fmt == "pcd":
        write_pcd(path, scan_columns(scan))
    elif fmt == "bin":
        kitti.write_bin(path, scan.points, scan.intensity)
    else:  # npy: (N, 4) with intensity, (N, 3) without; labels and times are not kept
        array = (
            scan.points
            if scan.intensity is None
            else np.column_stack([scan.points, scan.intensity])
        )
        with atomic_open(path, "wb") as handle:
            np.save(handle, np.ascontiguousarray(array, dtype=np.float32))


def write_scan_folder(
    out_dir: str | Path,
    scans: Iterable[Scan],
    fmt: str = "ply",
    overwrite: bool = False,
    progress: bool = True,
) -> Path:
    """Write ``scans`` (sensor frame) as NNNNNN.<fmt> files, poses.txt (KITTI rows, sensor to
    world, when the scans have poses) and times.txt. PLY and PCD keep intensity, labels and
    per-point times; bin keeps intensity (zeros without); npy keeps intensity only.
    The folder appears only when complete; a non-empty ``out_dir`` needs ``overwrite``.
    """
    if fmt not in FOLDER_FORMATS:
        raise ValueError(f"unknown scan format {fmt!r}; choose one of {', '.join(FOLDER_FORMATS)}")
    with output_folder(out_dir, overwrite=overwrite) as partial:
        poses = OptionalColumn("poses")
        times = []
        for frame, scan in enumerate(
            tqdm(scans, desc=f"writing {fmt} scans", unit="scan", disable=not progress)
        ):
            write_scan_file(partial / f"{scan_name(frame)}.{fmt}", scan, fmt)
            poses.add(frame, scan.pose)
            times.append(scan.timestamp)
        if poses.present:
            kitti.write_kitti_poses(partial / "poses.txt", np.stack(poses.values))
        kitti.write_times(partial / "times.txt", np.asarray(times, dtype=np.float64))
    return Path(out_dir)
