"""The ego car's own body below the sensor: it blocks the rays it is in the way of and, in some
scans, returns a few of them from the hood and the trunk (1-3 m away), as real roof-mounted
sensors do. Such points are labelled static (9, SemanticKITTI has no ego-vehicle class)."""

from __future__ import annotations

import numpy as np

from staticmap.simulation.config_returns import ReturnsConfig

EGO_LABEL = 9
# Hood-to-trunk body under a roof-mounted sensor, sensor frame (x forward): x from, x to, half width.
_BODY_X, _BODY_HALF_WIDTH = (-2.5, 2.1), 0.92


def body_range(directions: np.ndarray, height: float) -> np.ndarray:
    """Range at which each sensor-frame ray enters the ego body (inf where it misses).

    The body is a box from the ground up to 1.0 m (hood and trunk level, lower for a sensor
    mounted below 1.6 m) under a sensor ``height`` metres above the ground."""
    top = min(1.0, height - 0.6) - height
    low = np.array([_BODY_X[0], -_BODY_HALF_WIDTH, -height])
    high = np.array([_BODY_X[1], _BODY_HALF_WIDTH, top])
    with np.errstate(divide="ignore", invalid="ignore"):
        inverse = 1.0 / directions
        a, b = low * inverse, high * inverse
    near = np.nanmax(np.minimum(a, b), axis=1)
    far = np.nanmin(np.maximum(a, b), axis=1)
    return np.where((far >= near) & (near > 0), near, np.inf)


def apply_self_returns(
    hit: dict,
    directions_sensor: np.ndarray,
    directions_world: np.ndarray,
    height: float,
    config: ReturnsConfig,
    rng: np.random.Generator,
) -> None:
    """Block the rays the body is in the way of; in a ``self_return_scans`` share of scans a
    ``self_return_share`` of those between 1 and 3 m return from the body."""
    body = body_range(directions_sensor, height)
    blocked = body < hit["range"]
    returns = blocked & (rng.random() < config.self_return_scans) & (body >= 1.0) & (body <= 3.0)
    returns &= rng.random(len(body)) < config.self_return_share
    lost = blocked & ~returns
    hit["range"][lost], hit["kind"][lost] = np.inf, 0
    hit["range"][returns], hit["kind"][returns] = body[returns], 4
    hit["labels"][returns], hit["reflectivity"][returns] = EGO_LABEL, 0.5
    hit["normals"][returns] = -directions_world[returns]
