"""An online mapper's outputs: the files of ``staticmap build``, written atomically."""

from __future__ import annotations

import uuid
from pathlib import Path

import numpy as np

from staticmap.config import write_config
from staticmap.local_frame import origin_comments
from staticmap.output_folder import output_folder
from staticmap.pipeline import outputs
from staticmap.pipeline.build import labelled_chunks
from staticmap.pipeline.files import FILES
from staticmap.pipeline.report import make_report, report_panels, write_report
from staticmap.pipeline.scoring import scan_truth, score_streamed


def save_online(mapper, out: Path, overwrite: bool, extra: dict) -> dict:
    """Maps, poses, labels, config.yaml, report.json (with the per-scan latency) and
    report.png of ``mapper`` (an ``OnlineMapper``) into ``out``; returns the report."""
    run_id = uuid.uuid4().hex
    with output_folder(
        out, overwrite=overwrite, inputs=[], command="stream", run_id=run_id
    ) as work:
        return _write(mapper, work, run_id, extra)


def _write(mapper, work: Path, run_id: str, extra: dict) -> dict:
    integrator, config = mapper.integrator, mapper.config
    result = mapper._decided()
    poses = np.asarray(mapper.poses)[: len(integrator.scans)]
    outputs.write_poses(work, poses, np.asarray(mapper.timestamps)[: len(poses)])
    comments = [f"run_id {run_id}", *origin_comments(mapper.origin)]
    outputs.write_maps(work, result, comments, labelled_chunks(work, integrator, mapper.kept))
    scores = None
    if mapper.labelled:
        scores = score_streamed(
            result,
            integrator.index,
            integrator.config.voxel_size,
            scan_truth(integrator, mapper.labelled),
            work_dir=integrator.work_dir,
        )
    from staticmap.pipeline.picture import plot_raster_panels

    plot_raster_panels(report_panels(result, poses, 200_000), work / FILES["picture"])
    write_config(config, work / FILES["config"])
    report = make_report(
        result,
        len(integrator.scans),
        scores,
        {},
        labeler=mapper.labeler.name,
        pose_source=mapper.pose_source,
        run_id=run_id,
        online={
            "latency": mapper.latency(),
            "closed": mapper.closed,
            "final_pass": bool(mapper.closed and config.online.final_pass),
            "waiting_scans": mapper.causal.waiting,
            "windows_predicted": mapper.causal.predicted,
            "free_space_rebuilds": mapper.space.rebuilds,
            "close": mapper.closing,
        },
        input_points=mapper.kept.points,
        map_origin=mapper.origin.tolist(),
        map_frame="local: the input frame minus map_origin (maps, poses.txt)",
        **extra,
    )
    write_report(work, report)
    return report
