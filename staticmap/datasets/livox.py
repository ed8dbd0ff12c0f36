"""Livox ``CustomMsg`` (livox_ros_driver and livox_ros_driver2): types and decoding.

A CustomMsg holds ``timebase`` (ns) and a list of CustomPoint with ``offset_time`` (ns after
timebase), x, y, z, 8-bit ``reflectivity``, ``tag`` and ``line``. The type definitions are
registered with the reader's typestore, so bags that do not embed them (ROS 2 sqlite3 bags
before Iron) can be read too.
"""

from __future__ import annotations

import numpy as np

CUSTOM_POINT = """\
uint32 offset_time
float32 x
float32 y
float32 z
uint8 reflectivity
uint8 tag
uint8 line
"""

CUSTOM_MSG = """\
std_msgs/Header header
uint64 timebase
uint32 point_num
uint8 lidar_id
uint8[3] rsvd
{package}/CustomPoint[] points
"""

PACKAGES = ("livox_ros_driver", "livox_ros_driver2")
CUSTOM_MSG_TYPES = tuple(f"{package}/msg/CustomMsg" for package in PACKAGES)


def livox_types() -> dict:
    """Type definitions of both drivers' CustomMsg, for ``Typestore.register``."""
    from rosbags.typesys import get_types_from_msg

    types: dict = {}
    for package in PACKAGES:
        types.update(get_types_from_msg(CUSTOM_POINT, f"{package}/msg/CustomPoint"))
        types.update(
            get_types_from_msg(CUSTOM_MSG.format(package=package), f"{package}/msg/CustomMsg")
        )
    return types


def decode_custom_msg(message, stamp_ns: int) -> dict:
    """Scan fields of a CustomMsg; times are seconds relative to the header stamp."""
    points = message.points
    xyz = np.array([(p.x, p.y, p.z) for p in points], dtype=np.float32).reshape(-1, 3)
    offsets = np.array([p.offset_time for p in points], dtype=np.int64)
    reflectivity = np.array([p.reflectivity for p in points], dtype=np.float32)
    times = (np.int64(message.timebase) - np.int64(stamp_ns) + offsets).astype(np.float64) * 1e-9
    return {"points": xyz, "intensity": reflectivity / 255.0, "times": times}
