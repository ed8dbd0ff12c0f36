"""Trajectory error against ground truth, computed as evo computes it.

- ATE: evo's ``evo_ape`` with ``--align`` (SE(3) Umeyama alignment, no scale) and the
  translation part: RMSE of the position errors after aligning the estimate onto the
  reference.
- RPE: evo's ``evo_rpe`` with the translation part (or the rotation angle), ``delta`` frames,
  consecutive pairs: E_i = (Q_i^-1 Q_{i+d})^-1 (P_i^-1 P_{i+d}) for reference Q and estimate P.

``tests/test_trajectory.py`` checks both against evo itself.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np


@dataclass
class TrajectoryError:
    """ATE and RPE statistics in metres and degrees."""

    ate_rmse: float
    ate_mean: float
    ate_max: float
    rpe_translation_rmse: float
    rpe_rotation_rmse_deg: float
    delta: int
    frames: int

    def as_dict(self) -> dict:
        return asdict(self)


def umeyama_alignment(source: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The rigid transform (4,4) that best maps points ``source`` (N,3) onto ``target`` (N,3)."""
    source, target = np.asarray(source, float), np.asarray(target, float)
    mu_s, mu_t = source.mean(0), target.mean(0)
    covariance = (target - mu_t).T @ (source - mu_s) / len(source)
    u, _, vt = np.linalg.svd(covariance)
    sign = np.eye(3)
    if np.linalg.det(u) * np.linalg.det(vt) < 0:
        sign[2, 2] = -1.0
    rotation = u @ sign @ vt
    transform = np.eye(4)
    transform[:3, :3] = rotation
    transform[:3, 3] = mu_t - rotation @ mu_s
    return transform


def align_trajectory(estimate: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """The estimate poses (N,4,4) moved rigidly onto the reference by their positions."""
    transform = umeyama_alignment(estimate[:, :3, 3], reference[:, :3, 3])
    return transform @ estimate


def absolute_trajectory_error(estimate: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Per-frame position error (N,) in metres after SE(3) alignment."""
    _check(estimate, reference)
    aligned = align_trajectory(estimate, reference)
    return np.linalg.norm(aligned[:, :3, 3] - reference[:, :3, 3], axis=1)


def relative_pose_errors(
    estimate: np.ndarray, reference: np.ndarray, delta: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pair translation error (m) and rotation error (deg) over ``delta`` frames."""
    _check(estimate, reference)
    if len(estimate) <= delta:
        return np.zeros(0), np.zeros(0)
    inv = np.linalg.inv
    ref_rel = inv(reference[:-delta]) @ reference[delta:]
    est_rel = inv(estimate[:-delta]) @ estimate[delta:]
    error = inv(ref_rel) @ est_rel
    translation = np.linalg.norm(error[:, :3, 3], axis=1)
    return translation, rotation_angle_deg(error[:, :3, :3])


def rotation_angle_deg(rotation: np.ndarray) -> np.ndarray:
    """Rotation angle (deg) of rotation matrices of shape (..., 3, 3)."""
    cos = np.clip((np.trace(rotation, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return np.degrees(np.arccos(cos))


def trajectory_error(
    estimate: np.ndarray, reference: np.ndarray, delta: int = 1
) -> TrajectoryError:
    """ATE (aligned) and RPE statistics of an estimate against a reference trajectory."""
    ate = absolute_trajectory_error(estimate, reference)
    rpe_t, rpe_r = relative_pose_errors(estimate, reference, delta)

    def rmse(values: np.ndarray) -> float:
        return float(np.sqrt(np.mean(values**2))) if len(values) else 0.0

    return TrajectoryError(
        ate_rmse=rmse(ate),
        ate_mean=float(ate.mean()),
        ate_max=float(ate.max()),
        rpe_translation_rmse=rmse(rpe_t),
        rpe_rotation_rmse_deg=rmse(rpe_r),
        delta=delta,
        frames=len(estimate),
    )


def _check(estimate: np.ndarray, reference: np.ndarray) -> None:
    if estimate.shape != reference.shape or estimate.shape[1:] != (4, 4):
        raise ValueError(
            f"trajectories must both be (N, 4, 4): got {estimate.shape} and {reference.shape}"
        )
    if len(estimate) < 3:
        raise ValueError("trajectory error needs at least 3 poses")
