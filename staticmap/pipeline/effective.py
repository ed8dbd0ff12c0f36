"""Every setting a build derives, computed in one place: the config a build runs with is the
``config.yaml`` it writes, and a build rerun from that file does the same.

Two moments, because the inputs arrive in two: what the machine and the labeler decide
(KISS-ICP's threads beside the worker, where adaptation starts) is fixed before the poses
(``before_poses``); what the drive and its poses decide (the free-space tolerances, the ground
margin, d_p for the pose source) once they are known (``after_poses``). A setting the user gave
is kept, except d_p, which follows the pose source and the refinement's residual
(``IntegratorConfig.for_pose_source``).
"""

from __future__ import annotations

import os

from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.derived import derived_integrator, given_fields


def before_poses(config: BuildConfig, with_worker: bool) -> BuildConfig:
    """``config`` with the settings fixed before any pose: KISS-ICP's threads and adaptation's
    start (the build's weights, its threads)."""
    odometry = config.poses.chain.odometry
    if with_worker and odometry.max_num_threads == 0:
        # KISS-ICP on the cores the worker leaves free: a second thread on the worker's core
        # costs more CPU than it gives.
        chain = config.poses.chain.model_copy(
            update={
                "odometry": odometry.model_copy(update={"max_num_threads": worker_free_cores()})
            }
        )
        config = config.model_copy(
            update={"poses": config.poses.model_copy(update={"chain": chain})}
        )
    adapt = config.adapt
    if config.labeler.weights is not None:  # adapt the weights the build would label with
        adapt = adapt.model_copy(update={"init": str(config.labeler.weights)})
    adapt = adapt.model_copy(update={"threads": config.labeler.threads})
    return config.model_copy(update={"adapt": adapt})


def worker_free_cores() -> int:
    """The cores this process may use, less the worker's one (at least one)."""
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return max(1, (cores or 1) - 1)


def after_poses(
    config: BuildConfig, facts: dict, pose_source: str, pose_residual_cm: float | None = None
) -> BuildConfig:
    """``config`` with the integrator's settings for this drive (``facts``: beam spacing,
    travel, ground spread), its poses' source and, where the refinement ran, their measured
    residual (``pose_residual_cm``)."""
    given = given_fields(config.integrator)  # what the user set, before derivation
    integrator = derived_integrator(config.integrator, facts, config.derived, given)
    if config.labeler.name != "mambamos" and "ground.mos_margin" not in given:
        # The margin is for a network's doubt; the oracle's labels are the truth.
        integrator = integrator.model_copy(
            update={"ground": integrator.ground.model_copy(update={"mos_margin": 0.0})}
        )
    integrator = integrator.for_pose_source(pose_source, pose_residual_cm)
    return config.model_copy(update={"integrator": integrator})
