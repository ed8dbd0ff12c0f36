"""Reader of ROS 1 bags (``.bag``) and ROS 2 bags (a folder with metadata.yaml, or one
``.db3`` / ``.mcap`` file) with the ``rosbags`` library (``pip install staticmap[ros]``).

One topic is read: a ``sensor_msgs/PointCloud2`` or a Livox ``CustomMsg`` topic, chosen with
``topic`` when the bag has several (a DataError lists them otherwise). Scan timestamps are the
header stamps (seconds); fields are decoded as ``staticmap.datasets.pointcloud2`` describes.
Opening reads the topic once for the stamps (not the points); scans are then read lazily,
streaming when read in order.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np

from staticmap.datasets.base import ScanSequence, drop_non_finite
from staticmap.datasets.livox import CUSTOM_MSG_TYPES, decode_custom_msg, livox_types
from staticmap.datasets.pointcloud2 import decode_pointcloud2, field_table
from staticmap.errors import DataError
from staticmap.scan import Scan

POINTCLOUD2 = "sensor_msgs/msg/PointCloud2"
SCAN_TYPES = (POINTCLOUD2, *CUSTOM_MSG_TYPES)
BAG_SUFFIXES = (".bag", ".db3", ".mcap")


def is_rosbag(path: Path) -> bool:
    return (path.is_file() and path.suffix in BAG_SUFFIXES) or (
        path.is_dir() and (path / "metadata.yaml").is_file()
    )


def _open_reader(path: Path):
    try:
        from rosbags.highlevel import AnyReader, AnyReaderError
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise DataError(
            path, "reading ROS bags needs the rosbags library: pip install 'staticmap[ros]'"
        ) from None
    typestore = get_typestore(Stores.LATEST)
    typestore.register(livox_types())
    reader = AnyReader([path], default_typestore=typestore)
    try:
        reader.open()
    except AnyReaderError as error:
        raise DataError(path, f"cannot read the bag ({error})") from None
    return reader


def header_stamp_ns(raw: bytes, ros2: bool) -> int:
    """The header stamp of a serialized message without decoding the rest: a ROS 1 header is
    (seq, sec, nsec), a ROS 2 message a 4-byte CDR encapsulation header then (sec, nanosec)."""
    order = "<"
    if ros2 and raw[1] == 0:  # encapsulation kind 0: big-endian CDR
        order = ">"
    sec, nsec = struct.unpack_from(order + "iI" if ros2 else "<II", raw, 4)
    return sec * 1_000_000_000 + nsec


class RosbagSequence(ScanSequence):
    """The scans of one topic of a ROS 1 or ROS 2 bag."""

    def __init__(self, path: str | Path, topic: str | None = None):
        self.path = Path(path)
        self._reader = _open_reader(self.path)
        self.format = "rosbag2" if self._reader.is2 else "rosbag1"
        self.topics = {
            name: {"type": info.msgtype, "messages": info.msgcount}
            for name, info in sorted(self._reader.topics.items())
        }
        self.topic = self._choose_topic(topic)
        self._connections = [c for c in self._reader.connections if c.topic == self.topic]
        self.msgtype = self._connections[0].msgtype
        log_times, stamps = [], []
        for _connection, log_time, raw in self._reader.messages(connections=self._connections):
            log_times.append(log_time)
            stamps.append(header_stamp_ns(raw, self._reader.is2))
        if not stamps:
            raise DataError(self.path, f"topic {self.topic} has no messages")
        self._log_times = np.asarray(log_times, dtype=np.int64)
        self._stamps_ns = np.asarray(stamps, dtype=np.int64)
        self.timestamps = self._stamps_ns.astype(np.float64) * 1e-9
        self._cursor = None
        self._next = -1

    def _choose_topic(self, topic: str | None) -> str:
        scans = {name: t for name, t in self.topics.items() if t["type"] in SCAN_TYPES}
        listing = ", ".join(
            f"{name} ({t['type']}, {t['messages']} messages)"
            for name, t in (scans or self.topics).items()
        )
        if topic is not None:
            if topic not in scans:
                raise DataError(
                    self.path,
                    f"no point-cloud topic {topic!r} in the bag "
                    f"(point-cloud topics: {listing or 'none'})",
                )
            return topic
        if not scans:
            raise DataError(
                self.path,
                "no sensor_msgs/PointCloud2 or Livox CustomMsg topic "
                f"in the bag (topics: {listing or 'none'})",
            )
        if len(scans) > 1:
            raise DataError(
                self.path, f"{len(scans)} point-cloud topics; choose one with --topic: {listing}"
            )
        return next(iter(scans))

    def __len__(self) -> int:
        return len(self._stamps_ns)

    def _raw(self, index: int) -> bytes:
        """The serialized message ``index``: streamed on from the last one when reading in
        order, else found again from its log time (and its rank among equal log times)."""
        if self._cursor is None or index != self._next:
            log_time = int(self._log_times[index])
            self._cursor = self._reader.messages(connections=self._connections, start=log_time)
            first = int(np.searchsorted(self._log_times, log_time))  # equal log times before it
            for _ in range(index - first):
                next(self._cursor)
        _connection, _log_time, raw = next(self._cursor)
        self._next = index + 1
        return raw

    def describe(self) -> dict:
        """What ``staticmap info`` shows beyond the scans: the topics and the fields read."""
        fields = [{"name": n, "type": t, "count": c} for n, t, c in self.fields()]
        return {
            "topic": self.topic,
            "message_type": self.msgtype,
            "topics": self.topics,
            "fields": fields,
        }

    def fields(self) -> list[tuple[str, str, int]]:
        """(name, type, count) of the fields of the first message."""
        message = self._reader.deserialize(self._raw(0), self.msgtype)
        if self.msgtype == POINTCLOUD2:
            return field_table(message)
        return [
            ("offset_time", "u4", 1),
            ("x", "f4", 1),
            ("y", "f4", 1),
            ("z", "f4", 1),
            ("reflectivity", "u1", 1),
            ("tag", "u1", 1),
            ("line", "u1", 1),
        ]

    def _read(self, index: int) -> Scan:
        message = self._reader.deserialize(self._raw(index), self.msgtype)
        stamp = int(self._stamps_ns[index])
        decode = decode_pointcloud2 if self.msgtype == POINTCLOUD2 else decode_custom_msg
        source = Path(f"{self.path}:{self.topic}")
        try:
            fields = decode(message, stamp)
        except ValueError as error:
            raise DataError(source, str(error), index) from None
        scan = Scan(index=index, timestamp=float(self.timestamps[index]), source=source, **fields)
        return drop_non_finite(scan)

    def close(self) -> None:
        if self._reader is not None:
            self._reader.close()
            self._reader = None
