"""Inputs of a build: the frame range, the poses the map uses, a writable output folder."""

from __future__ import annotations

import logging
from typing import Callable, Iterator

import numpy as np

from staticmap.errors import DataError
from staticmap.pipeline.config import PoseSourceConfig
from staticmap.scan import Scan, check_poses

logger = logging.getLogger(__name__)


def parse_frames(text: str | None, count: int) -> range:
    """'A:B' (either side may be empty) -> the frame indices of a sequence of ``count``."""
    if not text:
        return range(count)
    start, sep, stop = text.partition(":")
    try:
        if not sep:
            raise ValueError
        frames = range(count)[slice(int(start) if start else None, int(stop) if stop else None)]
    except ValueError:
        raise DataError(None, f"--frames {text!r}: expected A:B, e.g. 0:100") from None
    if len(frames) == 0:
        raise DataError(None, f"--frames {text!r} selects no frame of {count}")
    return frames


class FrameRange:
    """A view of frames ``frames`` of a sequence, itself a Sequence."""

    def __init__(self, sequence, frames: range):
        self.sequence, self.frames = sequence, frames
        self.format, self.path = sequence.format, sequence.path
        poses = getattr(sequence, "poses", None)
        self.poses = (
            None if poses is None else np.asarray(poses)[frames.start : frames.stop : frames.step]
        )

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, index: int) -> Scan:
        return self.sequence[self.frames[index]]

    def __iter__(self) -> Iterator[Scan]:
        for index in range(len(self)):
            yield self[index]

    @property
    def has_labels(self) -> bool:
        return bool(self.sequence.has_labels)


def resolve_poses(
    sequence,
    config: PoseSourceConfig,
    progress: bool = True,
    on_pose: Callable[[int, np.ndarray], None] | None = None,
    registration: dict | None = None,
) -> tuple[np.ndarray, np.ndarray, str]:
    """The (N, 4, 4) poses of the map, those of the MOS windows, and the name of their source.

    The MOS windows use the odometry poses (locally consistent, as the network was trained);
    the map uses ``config.source``. ``on_pose(position, MOS pose)`` sees every MOS pose as
    soon as it is known. ``registration``, when given, is filled with how the odometry's
    registration went (``OdometryRun.registration``: fits, poor and reseeded scans, each
    scan's fit quality; with ``smoothed``, the smoothed poses' too), or with the given poses'
    fit quality (``check_given``).
    """
    if config.source == "ground-truth":
        if sequence.poses is None:
            raise DataError(
                sequence.path,
                "the sequence has no ground-truth poses; use poses.source: smoothed or odometry",
            )
        # Whatever the reader: a NaN or non-rotation pose stops here, not in poses.txt.
        ground_truth = check_poses(
            sequence.path, sequence.poses, getattr(getattr(sequence, "frames", None), "start", 0)
        )
        for position, pose in enumerate(ground_truth if on_pose is not None else ()):
            on_pose(position, pose)
        if registration is not None and config.check_poses:
            registration.update(check_given(sequence, ground_truth, config))
        poses = ground_truth
        if config.refine_given and len(ground_truth) >= 2:  # one scan has nothing to fit to
            poses, refinement = refined_given(sequence, ground_truth, config)
            if registration is not None:
                registration["refinement"] = refinement
        return poses, ground_truth, "ground-truth"
    from staticmap.poses.pipeline import estimate_poses

    result = estimate_poses(sequence, config.chain, progress=progress, on_pose=on_pose)
    odometry = np.asarray(result.odometry.poses, np.float64)
    poses = np.asarray(result.poses, np.float64) if config.source == "smoothed" else odometry
    if registration is not None:
        registration.update(result.odometry.registration())
        registration["checked_poses"] = "odometry"
        if config.source == "smoothed" and result.refinement is not None:
            registration["refinement"] = result.refinement
        graph = result.graph_poses if result.refinement is not None else poses
        if config.source == "smoothed" and config.check_poses:
            registration["smoothed_quality"] = (
                registration["quality"]  # no closure moved a pose: the odometry's fit
                if np.allclose(graph, odometry, rtol=0, atol=1e-6)
                else check_given(sequence, poses, config, "smoothed")["quality"]
            )
    return poses, odometry, config.source


# Given poses are replaced by refined ones only where the refinement lowers their median
# residual below this share of theirs: exact poses (simulated drives) keep theirs to 0.3 %.
REFINED_GIVEN_GAIN = 0.8


def refined_given(sequence, poses: np.ndarray, config: PoseSourceConfig) -> tuple[np.ndarray, dict]:
    """Given poses refined scan to map (``poses.chain.refine``) and what it did; the given
    ones where it could not lower their fit by more than a fifth (a round on the coarse planes
    decides whether the whole refinement runs)."""
    from kiss_icp.voxelization import voxel_down_sample

    from staticmap.poses.odometry import range_mask
    from staticmap.poses.pipeline import resolve_config
    from staticmap.poses.refine import refine_poses

    odometry = resolve_config(config.chain, sequence).odometry
    refine = config.chain.refine
    clouds = []
    for scan in sequence:
        points = scan.points[range_mask(scan.points, odometry.min_range, odometry.max_range)]
        clouds.append(voxel_down_sample(np.asarray(points, np.float64), refine.reference_voxel))
    # one round on the coarse planes first: exact poses do not move (their residual stays to
    # 0.3 %), loose ones drop by 40 % and more; only those get the whole refinement
    probe = refine_poses(
        clouds,
        poses,
        refine.model_copy(
            update={
                "coarse_rounds": 0,
                "rounds": 1,
                "map_voxel": refine.coarse_voxel,
                "max_distance": refine.coarse_voxel,
            }
        ),
    )
    result = probe
    if probe.residual_after_cm < REFINED_GIVEN_GAIN * probe.residual_before_cm:
        result = refine_poses(clouds, poses, refine)
    applied = (
        result is not probe
        and result.residual_after_cm < REFINED_GIVEN_GAIN * result.residual_before_cm
    )
    logger.info(
        "given poses refined: residual %.2f -> %.2f cm: %s",
        result.residual_before_cm,
        result.residual_after_cm,
        "the refined poses make the map" if applied else "the given poses kept",
    )
    report = {**result.as_dict(), "applied": bool(applied)}
    if result is probe:  # its residuals are on the coarse planes: say so
        report["probe_voxel"] = refine.coarse_voxel
    return (result.poses if applied else poses), report


def check_given(sequence, poses: np.ndarray, config: PoseSourceConfig, name: str = "given") -> dict:
    """The ``registration`` entry of given (or smoothed) poses: each scan's fit against the
    map so far at these poses."""
    from staticmap.poses.given import check_given_poses
    from staticmap.poses.pipeline import resolve_config
    from staticmap.poses.quality_summary import summarize_quality, warn_about

    odometry = resolve_config(config.chain, sequence).odometry
    summary = summarize_quality(check_given_poses(sequence, poses, odometry))
    warn_about(summary, str(sequence.path), name)
    return {"checked_poses": name, "quality": summary}
