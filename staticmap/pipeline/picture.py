"""report.png as rasters: the look of ``topdown.draw_topdown`` at a third of the cost.

``draw_topdown`` scatters every point as a marker smaller than a pixel (shaded by height,
moving points red), and matplotlib draws 200,000 markers a panel one by one: 2.2 CPU s for
the two panels of a 64-beam build. Here each panel is one image at the axes' own pixel size:
a pixel that n points fall in is covered as n antialiased markers would cover it
(1 - (1 - c)^n, c the marker's share of a pixel) in their mean colour, then drawn with
``imshow``: 0.7 CPU s for the same picture (0.55 once savefig no longer draws it twice and
only the pixels with markers are covered: same bytes).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.files.atomic import atomic_path

STATIC_COVER = 0.17  # share of a pixel one static marker (s = 0.05 pt^2) covers at 150 dpi
MOVING_COVER = 0.5  # the moving markers are 3x larger (s = 0.15)
MOVING_RGB = np.array([0xE0, 0x30, 0x1E]) / 255.0  # draw_topdown's red
MARGIN = 0.05  # of the extent on each side, as matplotlib's autoscale leaves


def plot_raster_panels(panels: list[dict], path: str | Path, dpi: int = 150) -> Path:
    """Write a PNG of side-by-side top-down views; panels hold ``draw_topdown``'s arguments."""
    import matplotlib.pyplot as plt

    figure = raster_figure(panels, dpi)
    path = Path(path)
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=dpi, format="png")
    plt.close(figure)
    return path


def raster_figure(panels: list[dict], dpi: int = 150):
    """The figure of ``plot_raster_panels``: laid out, then each panel's limits widened to
    fill its box at one metre per metre, so titles, labels and ticks stay inside the figure
    whatever the map's shape."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(
        1, len(panels), figsize=(9 * len(panels), 7), squeeze=False, dpi=dpi, layout="constrained"
    )
    for axis, panel in zip(axes[0], panels):
        _frame(axis, panel)
    for _ in range(2):  # the limits change the tick labels, which change the layout: twice
        figure.draw_without_rendering()
        for axis in axes[0]:
            fill_box(axis)
    # The layout is done: savefig would otherwise lay the figure out (and draw it) again.
    figure.set_layout_engine(None)
    for axis, panel in zip(axes[0], panels):
        _draw_raster(axis, panel["points"], panel.get("moving"))
    return figure


def fill_box(axis) -> None:
    """Widen the shorter of the axis's limits so that equal scales fill its whole box."""
    box = axis.get_position(original=True)
    width, height = box.width * axis.figure.get_figwidth(), box.height * axis.figure.get_figheight()
    (x0, x1), (y0, y1) = axis.get_xlim(), axis.get_ylim()
    need = (x1 - x0) * height / max(width, 1e-9)  # the y span that fills the box
    if need > y1 - y0:
        middle = (y0 + y1) / 2
        axis.set_ylim(middle - need / 2, middle + need / 2)
    else:
        middle, span = (x0 + x1) / 2, (y1 - y0) * width / max(height, 1e-9)
        axis.set_xlim(middle - span / 2, middle + span / 2)


def _frame(axis, panel: dict) -> None:
    """Limits, labels, title, trajectory and legend of one panel (everything but the points)."""
    points, moving = panel["points"], panel.get("moving")
    if len(points):
        low, high = points[:, :2].min(axis=0), points[:, :2].max(axis=0)
        pad = np.maximum(high - low, 1e-3) * MARGIN
        axis.set_xlim(low[0] - pad[0], high[0] + pad[0])
        axis.set_ylim(low[1] - pad[1], high[1] + pad[1])
    # equal scales come from the limits (``fill_box``): a fixed aspect would shrink the box
    # after the layout and leave titles and labels where the layout had put them
    axis.set_xlabel("x [m]")
    axis.set_ylabel("y [m]")
    axis.set_title(panel.get("title", ""))
    trajectory = panel.get("trajectory")
    if trajectory is not None:
        axis.plot(trajectory[:, 0], trajectory[:, 1], color="#1f77b4", lw=1.2, label="sensor path")
    if moving is not None and moving.any():  # an empty scatter: the legend's red marker
        name = panel.get("moving_name", "moving points")
        axis.scatter(
            [], [], s=0.15, c=[MOVING_RGB], linewidths=0, label=f"{name} ({int(moving.sum()):,})"
        )
    if (moving is not None and moving.any()) or trajectory is not None:
        axis.legend(loc="upper right", markerscale=20, fontsize=8)


def _draw_raster(axis, points: np.ndarray, moving: np.ndarray | None) -> None:
    """The points as one image filling the axes (after its layout)."""
    box = axis.get_window_extent()
    size = max(1, int(round(box.width))), max(1, int(round(box.height)))
    limits = axis.get_xlim(), axis.get_ylim()
    image = raster_image(points, moving, limits, size)
    axis.imshow(
        image,
        origin="lower",
        extent=(*limits[0], *limits[1]),
        interpolation="nearest",
        aspect="auto",
    )  # equal: fill_box
    axis.set_xlim(*limits[0])
    axis.set_ylim(*limits[1])


def raster_image(
    points: np.ndarray,
    moving: np.ndarray | None,
    limits: tuple[tuple[float, float], tuple[float, float]],
    size: tuple[int, int],
) -> np.ndarray:
    """(height, width, 3) RGB in [0, 1], row 0 at the bottom: the points seen from above
    within ``limits`` ((x0, x1), (y0, y1)), static ones shaded by height, moving ones red."""
    from matplotlib import colormaps
    from matplotlib.colors import Normalize

    moving = np.zeros(len(points), bool) if moving is None else np.asarray(moving, bool)
    width, height = size
    (x0, x1), (y0, y1) = limits

    def pixels(xy: np.ndarray) -> np.ndarray:
        i = np.clip(((xy[:, 0] - x0) / (x1 - x0) * width).astype(np.int64), 0, width - 1)
        j = np.clip(((xy[:, 1] - y0) / (y1 - y0) * height).astype(np.int64), 0, height - 1)
        return j * width + i

    image = np.ones((height * width, 3))
    static = points[~moving]
    if len(static):
        low, high = np.percentile(static[:, 2], [2, 98])
        span = max(high - low, 1e-6)  # a flat map: mid grey, not white
        shade = Normalize(low - span * 0.6, low + span)  # draw_topdown's grey range
        colour = colormaps["Greys"](shade(static[:, 2]))[:, :3]
        image = _cover(image, pixels(static), colour, STATIC_COVER)
    if moving.any():
        image = _cover(
            image, pixels(points[moving]), np.tile(MOVING_RGB, (moving.sum(), 1)), MOVING_COVER
        )
    return image.reshape(height, width, 3)


def _cover(image: np.ndarray, pixel: np.ndarray, colour: np.ndarray, cover: float) -> np.ndarray:
    """``image`` (pixels x 3) under markers of ``colour`` at ``pixel``, each covering
    ``cover`` of its pixel: n of them cover 1 - (1 - cover)^n, in their mean colour. Only
    the pixels with a marker change (most of a panel is empty)."""
    count = np.bincount(pixel, minlength=len(image))
    touched = np.flatnonzero(count)
    count = count[touched]
    mean = (
        np.stack(
            [
                np.bincount(pixel, weights=colour[:, c], minlength=len(image))[touched]
                for c in range(3)
            ],
            axis=1,
        )
        / count[:, None]
    )
    alpha = (1.0 - (1.0 - cover) ** count)[:, None]
    image[touched] = image[touched] * (1.0 - alpha) + mean * alpha
    return image
