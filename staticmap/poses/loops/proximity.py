"""Loop candidates from the odometry trajectory itself: an earlier local map near this one.

LiDAR SLAM systems (LeGO-LOAM, LIO-SAM, KISS-SLAM) propose a loop wherever the estimated
trajectory comes back within a search radius of an old pose that is far enough back in path and
time (here: local maps whose scan positions centre near each other). The radius grows with the path travelled since that old pose, because odometry drift
grows with it. Place recognition (map_closures) needs features that match; this source needs
nothing but the pose prior, so it finds the revisits map_closures misses (plain streets, a
revisit in the opposite direction), while map_closures finds revisits after drift too large for
any radius. Both kinds of candidate go through the same ICP and gates (``loop_verify``).

After a verified closure the trajectory's drift near the revisit is known: ``Correction`` moves
later anchors by it, so the next maps of the same revisit are looked for where they really are
(SLAM systems get this from the optimised map; here the last closure gives it without a solve).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydantic import BaseModel, Field


class ProximityConfig(BaseModel):
    """Search radius and separation of the proximity candidate source."""

    radius: float = Field(
        30.0,
        gt=0,
        description="m between map centres (mean scan position) at zero travel: maps "
        "hold everything within the sensor's range (60-120 m) of 20 m of road, so maps whose "
        "centres are more than a local map apart along a street still share many voxels (by the "
        "simulated towns' ground truth, maps a local map or more apart are revisits); only the "
        "nearest ``max_candidates`` are tried",
    )
    radius_per_m: float = Field(
        0.03,
        ge=0,
        description="radius growth per m of path since the earlier map: room for odometry "
        "drift (KISS-ICP drifts well under 1 %; a 3 % cone also keeps a 1-2 deg heading error)",
    )
    max_radius: float = Field(
        40.0,
        gt=0,
        description="m; beyond this the prior is no guess ICP "
        "can start from, and place recognition has to find the revisit",
    )
    min_travel: float = Field(
        60.0,
        ge=0,
        description="m of odometry path between the two maps: maps nearer along the "
        "path were placed by the same stretch of odometry and a closure between them corrects "
        "nothing (three local maps)",
    )
    min_scans: int = Field(
        50,
        ge=0,
        description="scans between the two anchors: a car that stood "
        "still has no loop with its own past",
    )
    max_candidates: int = Field(
        2, ge=1, description="nearest earlier maps tried per local map; each costs one ICP"
    )
    icp_correction_per_m: float = Field(
        0.05,
        ge=0,
        description="m the verifying ICP may move a proximity guess per m of path "
        "since the earlier map, on top of max_icp_correction: the prior is only as good as the "
        "odometry's drift, while a place-recognition guess comes from matched features",
    )
    correction_travel: float = Field(
        150.0,
        ge=0,
        description="m of path after a verified closure over which its drift "
        "correction moves the prior; farther on the drift has grown again",
    )
    retry_shift: float = Field(
        0.5,
        ge=0,
        description="m: a later round retries a pair already tried only if its guess "
        "moved more than this (or ``retry_turn_deg``); ICP with 1 m correspondences started "
        "nearer than that to a failed start ends in the same place",
    )
    retry_turn_deg: float = Field(
        1.0,
        ge=0,
        description="deg, see ``retry_shift`` (1 deg moves "
        "a point 20 m away, a local map's length, by 0.35 m)",
    )


@dataclass
class Correction:
    """World-to-world transform from the last verified closure: odometry frame -> old frame."""

    transform: np.ndarray
    travel: float


def correction_from(
    closure, query_pose: np.ndarray, reference_pose: np.ndarray, travel: float
) -> Correction:
    """The correction a verified closure implies: where the query anchor is in the old map."""
    corrected_query = reference_pose @ closure.relative_pose
    return Correction(corrected_query @ np.linalg.inv(query_pose), travel)


def proximity_candidates(
    query, maps: list, config: ProximityConfig, correction: Correction | None = None
) -> list[tuple[object, np.ndarray]]:
    """Earlier maps near ``query`` as (reference map, T_query_ref guess), nearest first.

    Maps carry ``pose`` (odometry anchor pose), ``centre`` (mean odometry scan position),
    ``travel`` (odometry path at the anchor, m) and ``anchor`` (scan index).
    """
    pose, centre = query.pose, np.asarray(query.centre, float)
    if correction is not None and query.travel - correction.travel <= config.correction_travel:
        pose = correction.transform @ pose
        centre = correction.transform[:3, :3] @ centre + correction.transform[:3, 3]
    found = []
    for reference in maps:
        travelled = query.travel - reference.travel
        if travelled < config.min_travel or query.anchor - reference.anchor < config.min_scans:
            continue
        radius = min(config.radius + config.radius_per_m * travelled, config.max_radius)
        distance = float(np.linalg.norm(centre - reference.centre))
        if distance <= radius:
            found.append((distance, reference))
    found.sort(key=lambda pair: pair[0])
    return [
        (reference, np.linalg.inv(pose) @ reference.pose)
        for _, reference in found[: config.max_candidates]
    ]
