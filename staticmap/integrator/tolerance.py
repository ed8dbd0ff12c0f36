"""How far before its end each ray stops marking free space, beside ``sensor_noise``.

Two things make a surface's place uncertain along the ray that hit it:

* grazing incidence on the ground: a ray to the ground at depression angle a stays within
  ``ground.band`` metres above a flat ground for the last band / sin(a) metres of its way; it
  marks nothing there (at most ``ground.max_share`` of its range);
* range: the beams fan out, and between two beams a surface is unseen; at range r it lies up
  to r x the beam spacing from where either beam says (``ground.range_growth``, derived by the
  build from the scans' beam spacing).
"""

from __future__ import annotations

import numpy as np

from staticmap.integrator.config import IntegratorConfig

MIN_DEPRESSION = 1e-3  # sin of the smallest depression angle: level rays get the share's cap


def end_tolerance(
    points: np.ndarray, origin: np.ndarray, ground: np.ndarray | None, config: IntegratorConfig
) -> np.ndarray | None:
    """Metres per point (float64) left out before each ray's end, or None where nothing is (no
    ground point and no range growth: the rays are cast as without tolerance)."""
    settings = config.ground
    has_ground = ground is not None and settings.band > 0 and bool(np.any(ground))
    if not has_ground and settings.range_growth <= 0:
        return None
    rays = np.asarray(points, np.float64) - np.asarray(origin, np.float64).reshape(1, 3)
    ranges = np.linalg.norm(rays, axis=1)
    extra = ranges * settings.range_growth
    if has_ground:
        ground = np.asarray(ground, bool)
        with np.errstate(divide="ignore", invalid="ignore"):
            depression = np.maximum(-rays[ground, 2] / ranges[ground], MIN_DEPRESSION)
        extra[ground] += np.minimum(settings.band / depression, settings.max_share * ranges[ground])
    return extra
