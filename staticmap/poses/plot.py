"""Top-down plot of trajectories (ground truth, odometry, smoothed) and loop closures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from mambamos.files.atomic import atomic_path


def plot_trajectories(
    path: str | Path,
    trajectories: dict[str, np.ndarray],
    closures: list[tuple[int, int]] = (),
    closure_poses: str | None = None,
    title: str = "",
) -> None:
    """Write a PNG: each (N,4,4) trajectory in x-y, closures as lines between their scans
    on the trajectory named ``closure_poses`` (default: the last one)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figure, axes = plt.subplots(figsize=(7, 7))
    styles = {
        "ground truth": ("k", "--"),
        "odometry": ("tab:red", "-"),
        "smoothed": ("tab:blue", "-"),
    }
    for name, poses in trajectories.items():
        colour, line = styles.get(name, (None, "-"))
        axes.plot(poses[:, 0, 3], poses[:, 1, 3], line, color=colour, lw=1.2, label=name)
    if trajectories:
        on = trajectories[closure_poses or list(trajectories)[-1]]
        for k, (source, target) in enumerate(closures):
            a, b = on[source, :2, 3], on[target, :2, 3]
            axes.plot(
                [a[0], b[0]],
                [a[1], b[1]],
                "-",
                color="tab:green",
                lw=2,
                alpha=0.8,
                label="loop closures" if k == 0 else None,
            )
            axes.plot([a[0], b[0]], [a[1], b[1]], "o", color="tab:green", ms=4)
        first = next(iter(trajectories.values()))
        axes.plot(first[0, 0, 3], first[0, 1, 3], "k*", ms=10, label="start")
    axes.set_aspect("equal", adjustable="datalim")
    axes.set_xlabel("x [m]")
    axes.set_ylabel("y [m]")
    axes.set_title(title)
    axes.grid(alpha=0.3)
    axes.legend(loc="best", fontsize=8)
    figure.tight_layout()
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=120)
    plt.close(figure)
