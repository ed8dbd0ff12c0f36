"""Decode a ``sensor_msgs/PointCloud2`` message into scan fields (points, intensity, times).

Field names differ by driver; the first present of each list is used:

* intensity: ``intensity``, ``reflectivity``, ``remission``, ``i``. Scan intensity is a
  remission in [0, 1]: float values already in [0, 1] are kept, larger ones (Velodyne's
  0-255 floats, 8-bit reflectivity) are divided by 255 and clipped at 1.
* per-point time: ``time`` (Velodyne, float32 s relative to the stamp), ``t`` (Ouster, uint32
  ns relative), ``timestamp`` (Hesai, float64 absolute s; livox_ros_driver2, float64 absolute
  ns), ``offset_time`` (Livox, uint32 ns relative). Integers are nanoseconds; absolute values
  (recognised by their size: after the year 1973) have the header stamp subtracted, so
  ``Scan.times`` is always seconds relative to the scan timestamp.
"""

from __future__ import annotations

import numpy as np

INTENSITY_FIELDS = ("intensity", "reflectivity", "remission", "i")
TIME_FIELDS = ("time", "t", "timestamp", "offset_time")
# sensor_msgs/PointField datatype ids -> numpy scalar types.
POINT_FIELD_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}
# Times above these are absolute (epoch) rather than relative to the scan: 1e8 s is 1973.
ABSOLUTE_SECONDS = 1e8
ABSOLUTE_NANOSECONDS = 1e17


def field_table(message) -> list[tuple[str, str, int]]:
    """(name, numpy type, count) of every field of a PointCloud2 message."""
    return [(f.name, POINT_FIELD_TYPES.get(f.datatype, "?"), f.count) for f in message.fields]


def structured_points(message) -> np.ndarray:
    """The message's points as a structured array of its named fields (one row per point)."""
    order = ">" if message.is_bigendian else "<"
    names, formats, offsets = [], [], []
    for field in message.fields:
        kind = POINT_FIELD_TYPES.get(field.datatype)
        if kind is None:
            raise ValueError(f"field {field.name!r} has unknown datatype {field.datatype}")
        names.append(field.name)
        formats.append((order + kind, (field.count,)) if field.count > 1 else order + kind)
        offsets.append(field.offset)
    dtype = np.dtype(
        {"names": names, "formats": formats, "offsets": offsets, "itemsize": message.point_step}
    )
    data = np.asarray(message.data, dtype=np.uint8).reshape(-1)
    rows, width, step = message.height, message.width, message.point_step
    if len(data) < rows * message.row_step or message.row_step < width * step:
        raise ValueError(
            f"{len(data)} data bytes for {rows} rows of {message.row_step} bytes "
            f"({width} points of {step} bytes)"
        )
    # Rows may be padded (row_step > width * point_step): cut each row to its points.
    data = data[: rows * message.row_step].reshape(rows, message.row_step)[:, : width * step]
    return np.ascontiguousarray(data).view(dtype).reshape(-1)


def scale_intensity(values: np.ndarray) -> np.ndarray:
    values = values.astype(np.float32)
    if values.size and float(np.nanmax(values)) > 1.0:
        values = values / 255.0
    return np.clip(values, 0.0, 1.0)


def relative_times(values: np.ndarray, stamp_ns: int) -> np.ndarray:
    """Per-point times in seconds relative to the stamp, from any of the conventions above."""
    if values.dtype.kind in "iu":  # nanoseconds, relative (or absolute when huge)
        ns = values.astype(np.int64)
        if ns.size and float(np.median(ns)) > ABSOLUTE_NANOSECONDS:
            ns = ns - np.int64(stamp_ns)
        return ns.astype(np.float64) * 1e-9
    seconds = values.astype(np.float64)
    middle = float(np.nanmedian(seconds)) if seconds.size else 0.0
    if middle > ABSOLUTE_NANOSECONDS:  # float nanoseconds since the epoch
        return (seconds - float(stamp_ns)) * 1e-9
    if middle > ABSOLUTE_SECONDS:  # seconds since the epoch
        return seconds - stamp_ns * 1e-9
    return seconds


def decode_pointcloud2(message, stamp_ns: int) -> dict:
    """Scan fields of a PointCloud2: ``points`` (N, 3), ``intensity`` and ``times`` or None.

    Organized clouds (``is_dense`` false) mark missing returns with NaN: those points are
    dropped here, quietly, as they are not bad data (``kept`` marks the others, so per-point
    outputs keep one entry per point of the message).
    """
    cloud = structured_points(message)
    names = cloud.dtype.names or ()
    missing = [axis for axis in "xyz" if axis not in names]
    if missing:
        raise ValueError(f"no {'/'.join(missing)} field (fields: {', '.join(names)})")
    points = np.stack([cloud[a].astype(np.float32) for a in "xyz"], axis=1)
    intensity_name = next((n for n in INTENSITY_FIELDS if n in names), None)
    time_name = next((n for n in TIME_FIELDS if n in names), None)
    fields = {
        "points": points,
        "intensity": None if intensity_name is None else scale_intensity(cloud[intensity_name]),
        "times": None if time_name is None else relative_times(cloud[time_name], stamp_ns),
    }
    if not message.is_dense:
        finite = np.isfinite(points).all(axis=1)
        if not finite.all():
            fields = {k: None if v is None else v[finite] for k, v in fields.items()}
            fields["kept"] = finite
    return fields
