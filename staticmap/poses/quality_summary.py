"""A drive's fit qualities summed up: medians, extremes, and the scans that fit poorly.

Where a scan is judged (six inliers or more, see ``staticmap.poses.fit_quality``):

- it *fits poorly* when its inlier share is under ``POOR_INLIER_SHARE`` times the drive's
  median, or its rmse over ``POOR_RMSE_FACTOR`` times the median: its points do not lie on
  the surfaces the scans before it saw, so its pose (or the world) is off;
- it is *weakly constrained* when its ``weakest`` eigenvalue is under ``WEAK_SHARE`` times the
  drive's median or under ``WEAK_FLOOR``: a direction of its pose rests on almost nothing (a
  featureless corridor, a plane), whatever its residuals say.

Positions are scan positions in the sequence (as the other lists of ``registration``).
"""

from __future__ import annotations

import logging

import numpy as np

from staticmap.poses.fit_quality import ScanQuality

log = logging.getLogger(__name__)

POOR_INLIER_SHARE = 0.5
POOR_RMSE_FACTOR = 3.0
WEAK_SHARE = 0.1
WEAK_FLOOR = 5e-4
# Positions named in a warning at most (report.json lists them all).
NAMED = 10


def _rounded(value: float) -> float | None:
    return round(float(value), 6) if np.isfinite(value) else None


def summarize_quality(qualities: list[ScanQuality]) -> dict:
    """Median and extremes of the measures, and the positions of poor and weak scans."""
    rows = np.array([[q.inliers, q.rmse, q.weakest, q.sigma] for q in qualities], np.float64)
    rows = rows.reshape(-1, 4)
    inliers, rmse, weakest, sigma = rows.T
    judged = np.isfinite(rmse)
    summary: dict = {"judged_scans": int(judged.sum())}
    if not judged.any():
        return summary | {"poor_fit_scans": [], "weak_scans": []}
    median = {name: float(np.median(v[judged])) for name, v in zip("iRws", rows.T)}
    poor = judged & (
        (inliers < POOR_INLIER_SHARE * median["i"]) | (rmse > POOR_RMSE_FACTOR * median["R"])
    )
    weak = judged & ((weakest < WEAK_SHARE * median["w"]) | (weakest < WEAK_FLOOR))
    return summary | {
        "inliers_median": _rounded(median["i"]),
        "inliers_min": _rounded(inliers[judged].min()),
        "rmse_median": _rounded(median["R"]),
        "rmse_max": _rounded(rmse[judged].max()),
        "weakest_median": _rounded(median["w"]),
        "weakest_min": _rounded(weakest[judged].min()),
        "sigma_median": _rounded(median["s"]),
        "sigma_max": _rounded(sigma[judged].max()),
        "poor_fit_scans": np.flatnonzero(poor).tolist(),
        "weak_scans": np.flatnonzero(weak).tolist(),
    }


def warn_about(summary: dict, where: str, poses: str) -> None:
    """One warning per kind of bad scan, naming the first ``NAMED`` of them."""
    for key, what in (
        ("poor_fit_scans", "fit poorly at their %s poses (few points on the surfaces seen before)"),
        ("weak_scans", "are weakly constrained at their %s poses (a direction rests on little)"),
    ):
        positions = summary.get(key, [])
        if positions:
            named = ", ".join(map(str, positions[:NAMED])) + (
                " ..." if len(positions) > NAMED else ""
            )
            log.warning("%s: %d scans %s: %s", where, len(positions), what % poses, named)
