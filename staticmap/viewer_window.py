"""``staticmap view OUT``: the map in open3d's visualizer window, as kiss-icp shows its maps.

Kept points grey by height, removed points red, the sensor path blue. Keys: 1 the raw map
(kept and removed), 2 the static map (kept only), 3 the removed points only, P the sensor path
on or off; open3d's own keys as usual (H prints them, mouse to turn and zoom, Q quits).
"""

from __future__ import annotations

import logging
import os
import sys

import numpy as np

from staticmap.errors import StaticMapError
from staticmap.viewer import MapView

logger = logging.getLogger(__name__)

KEYS = "1: raw map, 2: static map, 3: removed points, P: sensor path, H: open3d's keys, Q: quit"
REMOVED_RGB = (0.88, 0.19, 0.12)
PATH_RGB = (0.12, 0.47, 0.71)


def check_display() -> None:
    """StaticMapError on a Linux machine without a display (open3d would wait or crash)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise StaticMapError(
            "no display (DISPLAY is not set): draw the map into a picture "
            "with staticmap view OUT --save view.png"
        )


def show_window(view: MapView, title: str) -> None:
    """Open the visualizer on ``view`` (blocks until the window is closed)."""
    import open3d as o3d

    static, removed = _cloud(view.static, None), _cloud(view.points[view.removed], REMOVED_RGB)
    path = _path(view.path)
    shown = {"static": True, "removed": True, "path": path is not None}
    window = o3d.visualization.VisualizerWithKeyCallback()
    if not window.create_window(window_name=title, width=1280, height=800):
        raise StaticMapError(
            "cannot open a window (no display?): use staticmap view OUT --save view.png"
        )
    geometries = {"static": static, "removed": removed, "path": path}
    for geometry in geometries.values():
        if geometry is not None:
            window.add_geometry(geometry)
    window.get_render_option().point_size = 1.5

    def showing(static_on: bool, removed_on: bool):
        def callback(vis) -> bool:
            for name, on in (("static", static_on), ("removed", removed_on)):
                if shown[name] != on:
                    _toggle(vis, geometries[name], on)
                    shown[name] = on
            return True

        return callback

    def toggle_path(vis) -> bool:
        if geometries["path"] is not None:
            shown["path"] = not shown["path"]
            _toggle(vis, geometries["path"], shown["path"])
        return True

    window.register_key_callback(ord("1"), showing(True, True))
    window.register_key_callback(ord("2"), showing(True, False))
    window.register_key_callback(ord("3"), showing(False, True))
    window.register_key_callback(ord("P"), toggle_path)
    logger.info("keys: %s", KEYS)
    window.run()
    window.destroy_window()


def _toggle(vis, geometry, on: bool) -> None:
    if on:
        vis.add_geometry(geometry, reset_bounding_box=False)
    else:
        vis.remove_geometry(geometry, reset_bounding_box=False)


def _cloud(points: np.ndarray, rgb: tuple[float, float, float] | None):
    """An open3d cloud: one colour, or (``rgb`` None) grey shaded by height as report.png."""
    import open3d as o3d

    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    if rgb is not None:
        cloud.paint_uniform_color(rgb)
    elif len(points):
        low, high = np.percentile(points[:, 2], [2, 98])
        shade = np.clip((points[:, 2] - low) / max(high - low, 1e-6), 0, 1)
        grey = 0.75 - 0.6 * shade  # high points dark, the ground pale
        cloud.colors = o3d.utility.Vector3dVector(np.repeat(grey[:, None], 3, axis=1))
    return cloud


def _path(positions: np.ndarray):
    """The sensor path as a line set (None without poses)."""
    import open3d as o3d

    if len(positions) < 2:
        return None
    lines = np.c_[np.arange(len(positions) - 1), np.arange(1, len(positions))]
    path = o3d.geometry.LineSet(
        o3d.utility.Vector3dVector(positions.astype(np.float64)), o3d.utility.Vector2iVector(lines)
    )
    path.paint_uniform_color(PATH_RGB)
    return path
