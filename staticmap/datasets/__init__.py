"""Readers and writers of LiDAR sequences.

``open_sequence(path, sequence=None)`` picks the reader from the layout at ``path``:

* SemanticKITTI / KITTI odometry: ``velodyne/*.bin`` (+ ``labels/``, ``poses.txt``,
  ``calib.txt``, ``times.txt``), or a dataset root with ``sequence="08"``;
* the DynamicMap benchmark: ``pcd/*.pcd`` in the world frame with the pose in VIEWPOINT,
  and ``gt_cloud.pcd``;
* a folder of ``.bin``, ``.ply``, ``.pcd`` or ``.npy`` scans (+ ``poses.txt``);
* KITTI raw drives (``velodyne_points/data/*.bin``, ``timestamps.txt``, OXTS poses) and KITTI-360
  drives (``data_3d_raw/<drive>``, ``data_poses/<drive>/poses.txt``);
* ROS 1 ``.bag`` and ROS 2 bags (folder, ``.db3``, ``.mcap``) with ``rosbags``: PointCloud2 or
  Livox CustomMsg topics (``topic=``);
* Ouster ``.pcap`` (+ metadata ``.json``) and ``.osf`` with ``ouster-sdk``.

Every reader is lazy (a scan is read when indexed) and returns scans in the sensor frame.
Points with NaN/inf coordinates are dropped with a warning naming the file and the frame.
"""

from __future__ import annotations

from staticmap.datasets.detect import open_sequence
from staticmap.datasets.dynamicmap_writer import write_dynamicmap
from staticmap.datasets.folder_writer import write_scan_folder
from staticmap.datasets.rosbag_writer import write_rosbag
from staticmap.datasets.semantic_kitti_writer import write_semantic_kitti

__all__ = [
    "open_sequence",
    "write_dynamicmap",
    "write_rosbag",
    "write_scan_folder",
    "write_semantic_kitti",
]
