"""Choose a reader from what a path holds (like kiss-icp's dataloaders)."""

from __future__ import annotations

from pathlib import Path

from staticmap.errors import DataError
from staticmap.scan import Sequence

EXPECTED_LAYOUTS = (
    "velodyne/*.bin (SemanticKITTI / KITTI odometry sequence)",
    "sequences/NN/ (KITTI dataset root, with a sequence id)",
    "velodyne_points/data/*.bin (KITTI raw drive, or KITTI-360 data_3d_raw/<drive>)",
    "a ROS 1 .bag, a ROS 2 bag folder (metadata.yaml), .db3 or .mcap",
    "an Ouster .pcap (with its metadata .json) or .osf",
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


def find_kitti360_drive(root: Path, sequence: str) -> Path:
    """``root/data_3d_raw/<drive>`` for a drive name or number (``0`` or ``0000``)."""
    drives = sorted(p.name for p in (root / "data_3d_raw").iterdir() if p.is_dir())
    wanted = str(sequence).strip()
    for name in drives:
        if name == wanted or (wanted.isdigit() and f"_drive_{int(wanted):04d}_" in name):
            return root / "data_3d_raw" / name
    raise DataError(
        root / "data_3d_raw",
        f"drive {wanted!r} not found (available: {', '.join(drives) or 'none'})",
    )


def velodyne_points_drive(path: Path) -> Path | None:
    """The drive folder of a KITTI raw / KITTI-360 path (the drive, its velodyne_points/ or
    velodyne_points/data/), or None."""
    if path.name == "data" and path.parent.name == "velodyne_points":
        path = path.parent.parent
    elif path.name == "velodyne_points":
        path = path.parent
    return path if (path / "velodyne_points" / "data").is_dir() else None


def open_file(path: Path, topic: str | None) -> Sequence:
    """A sequence stored in one file: a ROS bag, an MCAP or an Ouster capture."""
    from staticmap.datasets.rosbag import BAG_SUFFIXES, RosbagSequence

    if path.suffix in BAG_SUFFIXES:
        return RosbagSequence(path, topic)
    if path.suffix in (".pcap", ".osf"):
        from staticmap.datasets.ouster import open_ouster

        return open_ouster(path)
    raise DataError(
        path,
        "expected a folder of scans, a ROS bag (.bag, .db3, .mcap) or an "
        "Ouster capture (.pcap, .osf), not this file",
    )


def open_sequence(
    path: str | Path, sequence: str | int | None = None, topic: str | None = None
) -> Sequence:
    """Open the sequence at ``path`` with the reader its layout calls for.

    ``sequence`` picks a sequence under a KITTI dataset root (``root/sequences/<id>``) or a
    drive under a KITTI-360 root; ``topic`` the point-cloud topic of a ROS bag.
    """
    from staticmap.datasets.dynamicmap import DynamicMapSequence
    from staticmap.datasets.folder import SCAN_SUFFIXES, ScanFolder
    from staticmap.datasets.kitti360 import Kitti360Drive
    from staticmap.datasets.kitti_raw import KittiRawDrive
    from staticmap.datasets.rosbag import RosbagSequence, is_rosbag
    from staticmap.datasets.semantic_kitti import SemanticKittiSequence

    path = Path(path).expanduser()
    if not path.exists():
        raise DataError(path, "no such file or folder")
    if path.is_file():
        return open_file(path, topic)
    if is_rosbag(path):
        return RosbagSequence(path, topic)
    if topic is not None:
        raise DataError(path, f"--topic {topic} is for ROS bags; this is a folder of scans")
    if sequence is not None:
        if (path / "data_3d_raw").is_dir():
            path = find_kitti360_drive(path, str(sequence))
        else:
            path = find_sequence_folder(path, str(sequence))
    drive = velodyne_points_drive(path)
    if drive is not None:
        return Kitti360Drive(drive) if drive.parent.name == "data_3d_raw" else KittiRawDrive(drive)
    if path.name == "velodyne" and not (path / "velodyne").is_dir():
        path = path.parent  # pointed at the scans of a KITTI sequence: read its labels and poses
    if (path / "velodyne").is_dir():
        return SemanticKittiSequence(path)
    if (path / "pcd").is_dir():
        return DynamicMapSequence(path)
    if (path / "data_3d_raw").is_dir():
        drives = sorted(p.name for p in (path / "data_3d_raw").iterdir() if p.is_dir())
        raise DataError(
            path,
            "a KITTI-360 root: choose a drive with --sequence (available: "
            f"{', '.join(drives) or 'none'})",
        )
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
