"""Top-down pictures of accumulated point clouds, moving points in another colour."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.files.atomic import atomic_path


def accumulate(sequence, step: int = 1, every_nth_point: int = 1, poses: np.ndarray | None = None):
    """World points and moving flags of every ``step``-th scan (ground-truth poses by default)."""
    from mambamos.labels import is_moving
    from staticmap.scan import world_scans

    points, moving = [], []
    keep = slice(None, None, every_nth_point)
    for scan, world in world_scans(sequence, poses, step):
        points.append(world[keep])
        flags = np.zeros(len(scan), bool) if scan.labels is None else is_moving(scan.labels)
        moving.append(flags[keep])
    return np.concatenate(points), np.concatenate(moving)


def draw_topdown(
    axis,
    points: np.ndarray,
    moving: np.ndarray | None,
    title: str = "",
    trajectory: np.ndarray | None = None,
    moving_name: str = "moving points",
) -> None:
    """Draw one top-down view on a matplotlib axis: static shaded by height, moving red."""
    moving = np.zeros(len(points), bool) if moving is None else moving
    static = points[~moving]
    low, high = np.percentile(static[:, 2], [2, 98]) if len(static) else (0, 1)
    axis.scatter(
        static[:, 0],
        static[:, 1],
        c=static[:, 2],
        s=0.05,
        cmap="Greys",
        vmin=low - (high - low) * 0.6,
        vmax=high,
        linewidths=0,
        rasterized=True,
    )
    if moving.any():
        axis.scatter(
            points[moving, 0],
            points[moving, 1],
            s=0.15,
            c="#e0301e",
            linewidths=0,
            rasterized=True,
            label=f"{moving_name} ({int(moving.sum()):,})",
        )
    if trajectory is not None:
        axis.plot(trajectory[:, 0], trajectory[:, 1], color="#1f77b4", lw=1.2, label="sensor path")
    axis.set_aspect("equal")
    axis.set_xlabel("x [m]")
    axis.set_ylabel("y [m]")
    axis.set_title(title)
    if moving.any() or trajectory is not None:
        axis.legend(loc="upper right", markerscale=20, fontsize=8)


def plot_panels(panels: list[dict], path: str | Path, dpi: int = 150) -> Path:
    """Write a PNG of side-by-side top-down views; each panel holds ``draw_topdown`` arguments."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(1, len(panels), figsize=(9 * len(panels), 7), squeeze=False)
    for axis, panel in zip(axes[0], panels):
        draw_topdown(axis, **panel)
    figure.tight_layout()
    path = Path(path)
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=dpi, format="png")
    plt.close(figure)
    return path


def plot_topdown(
    points: np.ndarray,
    moving: np.ndarray | None,
    path: str | Path,
    title: str = "",
    trajectory: np.ndarray | None = None,
    dpi: int = 150,
) -> Path:
    """Write a PNG: static points shaded by height, moving points red, optional trajectory."""
    return plot_panels(
        [{"points": points, "moving": moving, "title": title, "trajectory": trajectory}],
        path,
        dpi=dpi,
    )
