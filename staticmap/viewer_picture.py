"""``staticmap view OUT --save view.png``: the viewer's scene drawn without a display.

The map from above, as the interactive viewer opens it: kept points shaded by height, removed
points red, the sensor path blue. Drawn with matplotlib (report.png's raster, one panel), so it
needs no OpenGL: it works on a server, in CI and in the tests.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.viewer import MapView

MAX_POINTS = 400_000  # drawn; the legend gives the totals


def save_view(view: MapView, path: str | Path, show: str = "raw", dpi: int = 150) -> Path:
    """Write the top-down picture of ``view`` to ``path``; ``show``: raw (kept and removed),
    static (kept only) or removed (removed only)."""
    from staticmap.pipeline.picture import plot_raster_panels

    points, removed = _shown(view, show)
    if len(points) > MAX_POINTS:
        pick = np.sort(np.random.default_rng(0).choice(len(points), MAX_POINTS, replace=False))
        points, removed = points[pick], removed[pick]
    kept, gone = int((~view.removed).sum()), int(view.removed.sum())
    title = {
        "raw": f"raw map: {kept:,} points kept, {gone:,} removed (red)",
        "static": f"static map: {kept:,} points",
        "removed": f"removed points: {gone:,}",
    }[show]
    panel = {
        "points": points,
        "moving": removed,
        "title": title,
        "trajectory": view.path if len(view.path) else None,
        "moving_name": "removed points; drawn",
    }
    return plot_raster_panels([panel], path, dpi=dpi)


def _shown(view: MapView, show: str) -> tuple[np.ndarray, np.ndarray]:
    if show == "static":
        points = view.static
        return points, np.zeros(len(points), bool)
    if show == "removed":
        points = view.points[view.removed]
        return points, np.ones(len(points), bool)
    return view.points, view.removed
