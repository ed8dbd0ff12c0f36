"""Low-level KITTI / SemanticKITTI files: velodyne .bin, .label, poses.txt, calib.txt, times.txt.

Every reader raises ``DataError`` naming the file (and the frame where one is known);
every writer is atomic.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.files.atomic import atomic_open, write_text
from mambamos.files.reading import open_regular, read_bytes, read_text
from staticmap.errors import DataError
from staticmap.scan import check_poses

BIN_RECORD_BYTES = 16  # float32 x, y, z, remission
# No LiDAR return lies this far from its sensor (even a world-frame scan at UTM scale is
# within 1e7 m): a scan with such a coordinate is another file under a .bin name.
MAX_BIN_COORDINATE = 1e8


def read_bin(path: str | Path, frame: int | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Read a KITTI velodyne scan: (N, 3) float32 points and (N,) float32 remission."""
    path = Path(path)
    raw = read_bytes(path, "scan", frame)
    if len(raw) % BIN_RECORD_BYTES:
        raise DataError(
            path,
            f"size {len(raw)} bytes is not a multiple of {BIN_RECORD_BYTES} "
            "(expected float32 x, y, z, remission per point)",
            frame,
        )
    data = np.frombuffer(raw, dtype="<f4").reshape(-1, 4)
    _check_plausible(data[:, :3], path, frame)
    return np.ascontiguousarray(data[:, :3]), np.ascontiguousarray(data[:, 3])


def _check_plausible(points: np.ndarray, path: Path, frame: int | None) -> None:
    """DataError when the coordinates cannot be a LiDAR scan's (text or other bytes)."""
    with np.errstate(invalid="ignore"):
        far = np.abs(points[np.isfinite(points).all(axis=1)])
    largest = float(far.max()) if far.size else 0.0
    if largest > MAX_BIN_COORDINATE:
        raise DataError(
            path,
            f"not a LiDAR scan: a coordinate of {largest:.2g} m (a .bin scan "
            "holds float32 x, y, z, remission in metres); is this file a scan?",
            frame,
        )


def write_bin(path: str | Path, points: np.ndarray, intensity: np.ndarray | None = None) -> None:
    """Write (N, 3) points and optional (N,) remission (zeros without) as KITTI float32 x4."""
    points = np.asarray(points, dtype=np.float32).reshape(-1, 3)
    data = np.zeros((len(points), 4), dtype="<f4")
    data[:, :3] = points
    if intensity is not None:
        data[:, 3] = np.asarray(intensity, dtype=np.float32).reshape(-1)
    with atomic_open(path, "wb") as handle:
        handle.write(data.tobytes())


def read_label(
    path: str | Path, frame: int | None = None, expected: int | None = None
) -> np.ndarray:
    """Read a SemanticKITTI .label file: (N,) uint32, semantic id in the lower 16 bits.

    ``expected`` is the point count of the matching scan; a different count raises.
    """
    path = Path(path)
    if expected is not None:  # the size against the scan's point count, before reading
        with open_regular(path, "labels", frame) as (_handle, size):
            if size != 4 * expected:
                raise DataError(
                    path,
                    f"{size / 4:g} labels for a scan of {expected} points "
                    f"({size:,} bytes, not {4 * expected:,})",
                    frame,
                )
    raw = read_bytes(path, "labels", frame, limit=None if expected is None else 4 * expected)
    if len(raw) % 4:
        raise DataError(
            path, f"size {len(raw)} bytes is not a multiple of 4 (uint32 labels)", frame
        )
    labels = np.frombuffer(raw, dtype="<u4").astype(np.uint32)
    if expected is not None and len(labels) != expected:
        raise DataError(path, f"{len(labels)} labels for a scan of {expected} points", frame)
    return labels


def write_label(path: str | Path, labels: np.ndarray) -> None:
    with atomic_open(path, "wb") as handle:
        handle.write(np.asarray(labels).astype("<u4").tobytes())


def _read_rows(path: Path, width: int, what: str) -> np.ndarray:
    """Rows of ``width`` numbers, one per non-empty line; a bad row names its frame."""
    lines = read_text(path, what).splitlines()
    rows = []
    for line_number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        frame = len(rows)
        try:
            values = [float(token) for token in line.split()]
        except ValueError as error:
            raise DataError(path, f"line {line_number}: not a number ({error})", frame) from None
        if len(values) != width:
            raise DataError(
                path, f"line {line_number}: expected {width} numbers, got {len(values)}", frame
            )
        if not np.all(np.isfinite(values)):
            raise DataError(path, f"line {line_number}: non-finite {what}", frame)
        rows.append(values)
    return np.asarray(rows, dtype=np.float64).reshape(-1, width)


def read_kitti_poses(path: str | Path) -> np.ndarray:
    """Read KITTI poses (one row of 12 numbers, a 3x4 matrix, per frame) as (N, 4, 4)."""
    rows = _read_rows(Path(path), 12, "poses")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :4] = rows.reshape(-1, 3, 4)
    return check_poses(Path(path), poses)


def write_kitti_poses(path: str | Path, poses: np.ndarray) -> None:
    """Write (N, 4, 4) poses as KITTI rows of 12 numbers."""
    poses = np.asarray(poses, dtype=np.float64).reshape(-1, 4, 4)
    lines = [" ".join(f"{v:.15g}" for v in pose[:3, :4].reshape(-1)) for pose in poses]
    write_text(path, "".join(line + "\n" for line in lines))


def read_calib(path: str | Path) -> dict[str, np.ndarray]:
    """Read calib.txt lines ``NAME: 12 numbers`` as (3, 4) matrices keyed by name (P0..P3, Tr)."""
    path = Path(path)
    lines = read_text(path, "calibration").splitlines()
    calib = {}
    for line_number, line in enumerate(lines, start=1):
        if not line.strip():
            continue
        name, sep, values = line.partition(":")
        try:
            numbers = [float(token) for token in values.split()]
        except ValueError:
            numbers = []
        if not sep or len(numbers) != 12:
            raise DataError(path, f"line {line_number}: expected 'NAME: 12 numbers'")
        calib[name.strip()] = np.asarray(numbers).reshape(3, 4)
    return calib


def read_calib_tr(path: str | Path) -> np.ndarray:
    """The 4x4 ``Tr`` (LiDAR to camera) from calib.txt."""
    calib = read_calib(path)
    if "Tr" not in calib:
        raise DataError(path, f"no 'Tr' line (found: {', '.join(calib) or 'nothing'})")
    tr = np.eye(4)
    tr[:3, :4] = calib["Tr"]
    return tr


def write_calib(path: str | Path, tr: np.ndarray | None = None) -> None:
    """Write calib.txt with P0-P3 (identity projections) and Tr (default identity)."""
    tr = np.eye(4) if tr is None else np.asarray(tr, dtype=np.float64).reshape(4, 4)
    identity = np.eye(4)[:3, :4].reshape(-1)
    lines = [f"P{k}: " + " ".join(f"{v:.15g}" for v in identity) for k in range(4)]
    lines.append("Tr: " + " ".join(f"{v:.15g}" for v in tr[:3, :4].reshape(-1)))
    write_text(path, "\n".join(lines) + "\n")


def read_times(path: str | Path) -> np.ndarray:
    """Read times.txt: one timestamp in seconds per frame, (N,) float64."""
    return _read_rows(Path(path), 1, "timestamps").reshape(-1)


def write_times(path: str | Path, times: np.ndarray) -> None:
    write_text(path, "".join(f"{t:.9e}\n" for t in np.asarray(times, dtype=np.float64).reshape(-1)))
