"""Write a build's outputs, each atomically: maps, poses, labels."""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

import numpy as np

from mambamos.labels import MOVING_ID, STATIC_ID
from staticmap.integrator.result import MapResult, StreamedMap, map_chunks, map_sizes
from staticmap.io.kitti import write_kitti_poses, write_label
from staticmap.io.pcd_writer import PcdWriter
from staticmap.io.ply import PlyWriter
from staticmap.io.tum import write_tum_poses
from staticmap.pipeline.files import FILES


def write_maps(
    out: Path,
    result: MapResult | StreamedMap,
    comments: list[str] = (),
    chunks: Iterable[MapResult] | None = None,
) -> None:
    """static_map.ply (the kept points) and raw_map.ply (everything), x y z intensity, written
    chunk by chunk (a streamed map: scan by scan) in one pass.

    ``comments`` go into both headers (the build's run id and the map's origin); ``chunks``:
    the map's chunks where the caller reads them itself (the labels written on the way)."""

    def columns(chunk, mask):
        xyz = chunk.points[mask]
        return {"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2], "intensity": chunk.intensity[mask]}

    raw, static = map_sizes(result)
    dtypes = dict.fromkeys(("x", "y", "z", "intensity"), np.float32)
    with (
        PlyWriter(out / FILES["raw map"], dtypes, raw, comments) as raw_ply,
        PlyWriter(out / FILES["static map"], dtypes, static, comments) as static_ply,
    ):
        for chunk in map_chunks(result) if chunks is None else chunks:
            raw_ply.write(columns(chunk, slice(None)))
            static_ply.write(columns(chunk, chunk.static))


def write_dynamicmap_output(out: Path, result: MapResult | StreamedMap, method: str) -> Path:
    """The clean map as the DynamicMap benchmark expects a method's output: x y z PCD, written
    chunk by chunk (the static points' count is the report's, known before the first)."""
    path = out / f"{method}_output.pcd"
    _, static = map_sizes(result)
    specs = dict.fromkeys(("x", "y", "z"), (np.float32, 1))
    with PcdWriter(path, specs, static) as pcd:
        for chunk in map_chunks(result):
            xyz = chunk.points[chunk.static]
            pcd.write({"x": xyz[:, 0], "y": xyz[:, 1], "z": xyz[:, 2]})
    return path


def write_poses(out: Path, poses: np.ndarray, timestamps: np.ndarray) -> None:
    """poses.txt (KITTI rows of 12) and poses_tum.txt (the same writer as ``staticmap poses``)."""
    write_kitti_poses(out / FILES["poses"], poses)
    write_tum_poses(out / FILES["poses (TUM)"], timestamps, poses)


def scan_label_ids(moving: np.ndarray) -> np.ndarray:
    """SemanticKITTI ids of a scan's points: 251 moving, 9 static."""
    return np.where(moving, MOVING_ID, STATIC_ID).astype(np.uint32)


def write_scan_labels(out: Path, index: int, labels: np.ndarray) -> None:
    """labels/NNNNNN.label: one uint32 SemanticKITTI id per point of the input scan."""
    write_label(out / FILES["labels"] / f"{index:06d}.label", np.asarray(labels, np.uint32))
