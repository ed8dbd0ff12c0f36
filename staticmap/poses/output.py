"""Write the results of the poses chain: KITTI and TUM poses, trajectory.json, a plot."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from staticmap.poses.pipeline import PosesResult

FILES = {
    "odometry_poses": "odometry_poses.txt",
    "poses": "poses.txt",
    "poses_tum": "poses_tum.txt",
    "odometry_poses_tum": "odometry_poses_tum.txt",
    "summary": "trajectory.json",
    "plot": "trajectory.png",
}


def summary(result: PosesResult, sequence_path: str | Path | None = None) -> dict:
    """The content of trajectory.json."""
    status = np.asarray(result.odometry.status)
    return {
        "sequence": None if sequence_path is None else str(sequence_path),
        "scans": int(len(result.poses)),
        "loop_detection": result.config.detect_loops,
        "local_maps": result.local_maps,
        "loop_candidates": result.candidates,
        "loop_sources": result.config.loops.sources,
        "candidate_sources": result.sources,
        "closures": [c.as_dict() for c in result.closures],
        "rejected_closures": [dict(c.as_dict(), reason=why) for c, why in result.rejected],
        "degenerate_scans": np.flatnonzero(status == "degenerate").tolist(),
        "jump_scans": np.flatnonzero(status == "jump").tolist(),
        "registration": result.odometry.registration(),
        "refinement": result.refinement,
        "scan_quality": [q.as_dict() for q in result.odometry.qualities],
        "error": result.errors,
        "seconds": {k: round(v, 3) for k, v in result.seconds.items()},
        "config": result.config.model_dump(mode="json"),
        "files": FILES,
    }


def write_outputs(
    result: PosesResult,
    out: str | Path,
    reference: np.ndarray | None = None,
    sequence_path: str | Path | None = None,
) -> dict:
    """Write every output file into the folder ``out``; returns the summary written."""
    from mambamos.files.atomic import write_json
    from staticmap.io.kitti import write_kitti_poses
    from staticmap.io.tum import write_tum_poses
    from staticmap.poses.plot import plot_trajectories

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_kitti_poses(out / FILES["odometry_poses"], result.odometry.poses)
    write_kitti_poses(out / FILES["poses"], result.poses)
    write_tum_poses(out / FILES["poses_tum"], result.odometry.timestamps, result.poses)
    write_tum_poses(
        out / FILES["odometry_poses_tum"], result.odometry.timestamps, result.odometry.poses
    )
    data = summary(result, sequence_path)
    write_json(out / FILES["summary"], data)
    trajectories = {}
    if reference is not None and result.errors is not None:
        from staticmap.poses.trajectory import align_trajectory

        # Show the estimates in the ground-truth frame (aligned as the ATE is).
        trajectories["ground truth"] = np.asarray(reference, float)
        trajectories["odometry"] = align_trajectory(
            result.odometry.poses, trajectories["ground truth"]
        )
        trajectories["smoothed"] = align_trajectory(result.poses, trajectories["ground truth"])
    else:
        trajectories = {"odometry": result.odometry.poses, "smoothed": result.poses}
    title = f"{len(result.poses)} scans, {len(result.closures)} loop closures"
    if result.errors:
        title += (
            f"; ATE {result.errors['odometry']['ate_rmse']:.2f} m -> "
            f"{result.errors['smoothed']['ate_rmse']:.2f} m"
        )
    plot_trajectories(
        out / FILES["plot"],
        trajectories,
        [(c.source, c.target) for c in result.closures],
        "smoothed",
        title,
    )
    return data
