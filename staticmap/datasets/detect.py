"""Choose a reader from what a path holds (like kiss-icp's dataloaders)."""

from __future__ import annotations

from pathlib import Path

from staticmap.errors import DataError
from staticmap.scan import Sequence

EXPECTED_LAYOUTS = (
    "velodyne/*.bin (SemanticKITTI / KITTI odometry sequence)",
    "sequences/NN/ (KITTI dataset root, with a sequence id)",
    "pcd/*.pcd with gt_cloud.pcd (DynamicMap benchmark)",
    "a folder of *.bin, *.ply, *.pcd or *.npy scans",
)


def find_sequence_folder(root: Path, sequence: str) -> Path:
    """``root/sequences/08`` (or ``root/08``) for sequence ``"08"`` or ``"8"``."""
    wanted = str(sequence).strip()
    names = {wanted}
    if wanted.isdigit():
        names.add(f"{int(wanted):02d}")
    for parent in (root / "sequences", root):
        for name in sorted(names):
            if (parent / name).is_dir():
                return parent / name
    parent = root / "sequences" if (root / "sequences").is_dir() else root
    available = sorted(p.name for p in parent.iterdir() if p.is_dir()) if parent.is_dir() else []
    raise DataError(
        parent, f"sequence {wanted!r} not found (available: {', '.join(available) or 'none'})"
    )


def open_sequence(
    path: str | Path, sequence: str | int | None = None, topic: str | None = None
) -> Sequence:
    """Open the sequence at ``path`` with the reader its layout calls for.

    ``sequence`` picks a sequence under a KITTI dataset root (``root/sequences/<id>``);
    ``topic`` the PointCloud2 topic of a ROS bag.
    """
    from staticmap.datasets.dynamicmap import DynamicMapSequence
    from staticmap.datasets.folder import SCAN_SUFFIXES, ScanFolder
    from staticmap.datasets.semantic_kitti import SemanticKittiSequence

    path = Path(path).expanduser()
    if not path.exists():
        raise DataError(path, "no such file or folder")
    if not path.is_dir():
        raise DataError(path, "expected a folder of scans, not a file")
    if sequence is not None:
        path = find_sequence_folder(path, str(sequence))
    if path.name == "velodyne" and not (path / "velodyne").is_dir():
        path = path.parent  # pointed at the scans of a KITTI sequence: read its labels and poses
    if (path / "velodyne").is_dir():
        return SemanticKittiSequence(path)
    if (path / "pcd").is_dir():
        return DynamicMapSequence(path)
    if (path / "sequences").is_dir():
        available = sorted(p.name for p in (path / "sequences").iterdir() if p.is_dir())
        raise DataError(
            path,
            f"a dataset root: choose a sequence id (available: {', '.join(available) or 'none'})",
        )
    counts = {suffix: len(list(path.glob(f"*{suffix}"))) for suffix in SCAN_SUFFIXES}
    found = [suffix for suffix, count in counts.items() if count]
    if len(found) > 1:
        listing = ", ".join(f"{counts[s]} {s}" for s in found)
        raise DataError(path, f"scans of several formats ({listing}); keep one format per folder")
    if found:
        return ScanFolder(path, suffix=found[0])
    raise DataError(
        path, "no scans found in this folder, expected one of: " + "; ".join(EXPECTED_LAYOUTS)
    )
