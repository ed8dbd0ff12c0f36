"""Ouster captures for the tests, made with ouster-sdk's own writers from simulated scans.

Each scan's points are put into the range image of an OS-1-64 (512 x 10) with the simulator's
beam elevations: every point goes to the pixel whose beam direction is nearest (within 0.6
degrees), the nearest point of a pixel wins, and its range becomes the pixel's RANGE (mm).
Column timestamps sweep the 100 ms
of a turn. The frames are written as an OSF, or as lidar packets in a pcap with the metadata
JSON beside it.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

PERIOD_NS = 100_000_000
MAX_ANGLE = np.deg2rad(0.6)


def sensor_info():
    """A 512 x 10 sensor with the simulator's 64 beam elevations (HDL-64E), no per-beam azimuth
    offsets and an identity lidar-to-sensor transform, so simulated points fall on pixels (up
    to the simulator's per-scan azimuth phase, which turns a scan by under 0.35 degrees)."""
    from ouster.sdk import core

    from staticmap.simulation.lidar import beam_elevations

    info = core.SensorInfo.from_default(core.LidarMode._512x10)
    info.beam_altitude_angles = list(np.rad2deg(beam_elevations(info.h)))
    info.beam_azimuth_angles = [0.0] * info.h
    info.lidar_origin_to_beam_origin_mm = 0.0
    info.lidar_to_sensor_transform = np.eye(4)
    config = info.config
    config.udp_port_lidar, config.udp_port_imu = 7502, 7503  # the ports pcap.record uses
    info.config = config
    return info


def frame_of(info, scan, stamp_ns: int):
    from ouster.sdk import core
    from scipy.spatial import cKDTree

    lut = core.XYZLut(info)
    directions = lut(np.full((info.h, info.w), 100_000, np.uint32)).reshape(-1, 3)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    ranges = np.linalg.norm(scan.points.astype(np.float64), axis=1)
    distance, pixel = cKDTree(directions).query(scan.points / ranges[:, None])
    keep = np.flatnonzero(distance < MAX_ANGLE)
    keep = keep[np.argsort(-ranges[keep])]  # far first: the nearest point of a pixel wins
    image = np.zeros(info.h * info.w, np.uint32)
    image[pixel[keep]] = np.round(ranges[keep] * 1000).astype(np.uint32)
    reflectivity = np.zeros(info.h * info.w, np.uint32)
    if scan.intensity is not None:
        reflectivity[pixel[keep]] = np.round(scan.intensity[keep] * 255).astype(np.uint32)
    frame = core.LidarFrame(info)
    frame.field(core.ChanField.RANGE)[:] = image.reshape(info.h, info.w)
    frame.field(core.ChanField.REFLECTIVITY)[:] = reflectivity.reshape(info.h, info.w)
    frame.timestamp[:] = stamp_ns + np.arange(info.w) * (PERIOD_NS // info.w)
    frame.measurement_id[:] = np.arange(info.w)
    frame.status[:] = 1  # every column valid
    return frame


def write_capture(path: Path, scans, start_ns: int = 1_700_000_000_000_000_000) -> Path:
    """Write ``scans`` to ``path`` (.osf, or .pcap plus a .json beside it)."""
    from ouster.sdk import core, osf, pcap

    info = sensor_info()
    frames = []
    for k, scan in enumerate(scans):
        frame = frame_of(info, scan, start_ns + int(round(scan.timestamp * 1e9)))
        frame.frame_id = k
        frames.append(frame)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix == ".osf":
        writer = osf.Writer(str(path), info)
        for frame in frames:
            writer.save(0, frame)
        writer.close()
        return path
    packet_format = core.PacketFormat(info)
    packets = [
        packet
        for frame in frames
        for packet in core.frame_to_packets(frame, packet_format, info.init_id, int(info.sn))
    ]
    pcap.record(packets, str(path), lidar_port=7502, imu_port=7503)
    path.with_suffix(".json").write_text(info.to_json_string())
    return path
