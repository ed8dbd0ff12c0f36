"""Writer of scans as a ROS bag (ROS 1 ``.bag``, ROS 2 sqlite3 or MCAP) with ``rosbags``.

Scans become ``sensor_msgs/PointCloud2`` messages (x, y, z float32, intensity float32 0-255
as Velodyne drivers write it, and, for scans with per-point times, a time field in one
driver's convention) or Livox ``CustomMsg`` messages. Made for tests and for handing
simulated drives to ROS tools.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Iterable, Literal

import numpy as np

from mambamos.files.atomic import atomic_path
from staticmap.scan import Scan

BagKind = Literal["ros1", "sqlite3", "mcap"]
# Per-point time conventions: field name -> (numpy type, what it holds).
TIME_CONVENTIONS = {
    "time": ("f4", "seconds relative to the stamp (Velodyne)"),
    "t": ("u4", "nanoseconds relative to the stamp (Ouster)"),
    "timestamp": ("f8", "seconds since the epoch (Hesai)"),
    "offset_time": ("u4", "nanoseconds relative to the stamp (Livox)"),
}
_DATATYPES = {"f4": 7, "f8": 8, "u4": 6}


def _time_values(scan: Scan, field: str, stamp_ns: int) -> np.ndarray:
    times = scan.times
    if field == "timestamp":
        return stamp_ns * 1e-9 + times
    if field in ("t", "offset_time"):
        return np.round(times * 1e9).astype(np.uint32)
    return times.astype(np.float32)


def pointcloud2(typestore, scan: Scan, stamp_ns: int, frame_id: str, time_field: str | None):
    """A PointCloud2 message of one scan."""
    time_field = time_field if scan.times is not None else None  # no times: no time field
    names = ["x", "y", "z", "intensity"] + ([time_field] if time_field else [])
    kinds = ["f4"] * 4 + ([TIME_CONVENTIONS[time_field][0]] if time_field else [])
    dtype = np.dtype({"names": names, "formats": ["<" + k for k in kinds]})
    cloud = np.zeros(len(scan), dtype)
    for k, axis in enumerate("xyz"):
        cloud[axis] = scan.points[:, k]
    cloud["intensity"] = 0.0 if scan.intensity is None else scan.intensity * 255.0
    if time_field:
        cloud[time_field] = _time_values(scan, time_field, stamp_ns)
    types = typestore.types
    fields = [
        types["sensor_msgs/msg/PointField"](
            name=n, offset=dtype.fields[n][1], datatype=_DATATYPES[k], count=1
        )
        for n, k in zip(names, kinds)
    ]
    return types["sensor_msgs/msg/PointCloud2"](
        header=_header(typestore, stamp_ns, frame_id),
        height=1,
        width=len(scan),
        fields=fields,
        is_bigendian=False,
        point_step=dtype.itemsize,
        row_step=dtype.itemsize * len(scan),
        data=np.frombuffer(cloud.tobytes(), np.uint8),
        is_dense=True,
    )


def custom_msg(typestore, scan: Scan, stamp_ns: int, frame_id: str):
    """A livox_ros_driver2 CustomMsg of one scan (timebase = the stamp)."""
    point_type = typestore.types["livox_ros_driver2/msg/CustomPoint"]
    times = np.zeros(len(scan)) if scan.times is None else scan.times
    intensity = np.zeros(len(scan)) if scan.intensity is None else scan.intensity
    points = [
        point_type(
            offset_time=int(round(t * 1e9)),
            x=float(p[0]),
            y=float(p[1]),
            z=float(p[2]),
            reflectivity=int(round(i * 255)),
            tag=0,
            line=0,
        )
        for p, t, i in zip(scan.points, times, intensity)
    ]
    return typestore.types["livox_ros_driver2/msg/CustomMsg"](
        header=_header(typestore, stamp_ns, frame_id),
        timebase=stamp_ns,
        point_num=len(points),
        lidar_id=0,
        rsvd=np.zeros(3, np.uint8),
        points=points,
    )


def _header(typestore, stamp_ns: int, frame_id: str):
    types = typestore.types
    stamp = types["builtin_interfaces/msg/Time"](
        sec=stamp_ns // 1_000_000_000, nanosec=stamp_ns % 1_000_000_000
    )
    fields = types["std_msgs/msg/Header"].__dataclass_fields__
    extra = {"seq": 0} if "seq" in fields else {}
    return types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id, **extra)


def write_rosbag(
    path: str | Path,
    scans: Iterable[Scan],
    kind: BagKind = "mcap",
    topic: str = "/points",
    time_field: str | None = "time",
    livox: bool = False,
    stamp_offset: float = 0.0,
    frame_id: str = "lidar",
) -> Path:
    """Write ``scans`` to a bag: ``kind`` ros1 writes the file ``path`` (.bag), sqlite3 and
    mcap a ROS 2 bag folder ``path``. Header stamps are ``stamp_offset`` + scan timestamps."""
    from rosbags.typesys import Stores, get_typestore

    from staticmap.datasets.livox import livox_types

    if time_field is not None and time_field not in TIME_CONVENTIONS:
        raise ValueError(f"time_field {time_field!r} is not one of {sorted(TIME_CONVENTIONS)}")
    typestore = get_typestore(Stores.ROS1_NOETIC if kind == "ros1" else Stores.ROS2_HUMBLE)
    typestore.register(livox_types())
    msgtype = "livox_ros_driver2/msg/CustomMsg" if livox else "sensor_msgs/msg/PointCloud2"
    path = Path(path)
    if path.exists():
        raise FileExistsError(f"{path} exists; a bag is never overwritten")
    if kind == "ros1":
        from rosbags.rosbag1 import Writer

        with atomic_path(path) as tmp:
            tmp.unlink()  # the writer creates the file itself
            with Writer(tmp) as writer:
                _write_all(
                    writer,
                    typestore,
                    scans,
                    msgtype,
                    topic,
                    time_field,
                    stamp_offset,
                    frame_id,
                    typestore.serialize_ros1,
                )
        return path
    from rosbags.rosbag2 import StoragePlugin, Writer

    plugin = StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3
    path.parent.mkdir(parents=True, exist_ok=True)
    # Written under a temporary parent with its final name (the storage file and metadata.yaml
    # are named after the folder), then moved into place when complete.
    with tempfile.TemporaryDirectory(prefix=f".{path.name}.", dir=path.parent) as work:
        bag = Path(work) / path.name
        with Writer(bag, version=9, storage_plugin=plugin) as writer:
            _write_all(
                writer,
                typestore,
                scans,
                msgtype,
                topic,
                time_field,
                stamp_offset,
                frame_id,
                typestore.serialize_cdr,
            )
        os.replace(bag, path)
    return path


def _write_all(
    writer, typestore, scans, msgtype, topic, time_field, stamp_offset, frame_id, serialize
) -> None:
    connection = writer.add_connection(topic, msgtype, typestore=typestore)
    for scan in scans:
        stamp_ns = int(round((stamp_offset + scan.timestamp) * 1e9))
        if msgtype.endswith("CustomMsg"):
            message = custom_msg(typestore, scan, stamp_ns, frame_id)
        else:
            message = pointcloud2(typestore, scan, stamp_ns, frame_id, time_field)
        writer.write(connection, stamp_ns, serialize(message, msgtype))
