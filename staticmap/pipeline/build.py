"""The pipeline: sequence -> poses -> moving beliefs -> voxel map -> outputs and ghost report.

``build_static_map(sequence, config, out)`` runs every stage and returns the report dict.
Ground truth for SA/DA is every scan's points in the map's own frame (built with the same
poses the map uses), so pose error does not count against the integrator.
"""

from __future__ import annotations

import logging
import os
import uuid
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np
from tqdm import tqdm

from staticmap.pipeline import outputs
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.derived import derived_integrator, drive_facts, given_fields
from staticmap.pipeline.ego import cropped_view
from staticmap.pipeline.ground import GroundSegmenter, derived_ground
from staticmap.pipeline.inputs import FrameRange, parse_frames, resolve_poses
from staticmap.pipeline.report import make_report, report_panels, write_report
from staticmap.pipeline.scoring import scan_truth, score_streamed
from staticmap.pipeline.stages import PAUSE_ENV, StageTimer  # noqa: F401 (the crash tests)
from staticmap.config import write_config
from staticmap.errors import DataError
from staticmap.integrator import VoxelMapIntegrator
from staticmap.kept_points import KeptPoints
from staticmap.labelers import logit, make_labeler
from staticmap.labelers.preflight import check_labeler
from staticmap.labelers.process import LabelerProcess, LabelsLater, start_labeler_process
from mambamos.labels import is_moving
from staticmap.local_frame import check_in_grid, local_origin, origin_comments, shifted
from staticmap.output_folder import output_folder
from staticmap.progress import working

logger = logging.getLogger(__name__)


def build_static_map(sequence, config: BuildConfig | None, out: str | Path,
                     frames: str | None = None, progress: bool = True,
                     overwrite: bool = False) -> dict:
    """Build the clean static map of ``sequence`` into ``out``; returns the report.

    The run is written in a work folder beside ``out`` and moved into place when complete,
    so a failed or killed build leaves the previous result (or nothing). A non-empty ``out``
    is refused unless ``overwrite`` (which replaces the whole folder)."""
    config = config or BuildConfig()
    out = Path(out)
    run_id = uuid.uuid4().hex
    check_labeler(config.labeler)  # a wrong weights file or device fails now, not after the poses
    inputs = [sequence.path, config.labeler.weights if config.labeler.name == "mambamos" else None]
    with output_folder(out, overwrite=overwrite, inputs=inputs, command="build",
                       run_id=run_id) as work:
        report = _build(sequence, config, work, frames, progress, run_id)
        with StageTimer()("move"):
            pass  # the stage marker of the crash tests: complete, not yet in place
    return report


def _build(sequence, config: BuildConfig, out: Path, frames: str | None,
           progress: bool, run_id: str) -> dict:
    """Run every stage, writing the outputs into the (work) folder ``out``."""
    times = StageTimer()  # before the labeler process: the timeline starts with the build
    with times("crop"):  # odometry, MOS and the map all read the cropped scans
        view = cropped_view(FrameRange(sequence, parse_frames(frames, len(sequence))),
                            config.crop)
        # Settings from the data, once: they go into the effective config.yaml.
        config = config.model_copy(update={"ground": derived_ground(config.ground, view)})
    with ExitStack() as stack:  # stops a labeler process however the build ends
        process = None
        # Self-adaptation needs the poses before any label, so it labels in this process.
        if config.pipeline.labeler_process and config.labeler.name == "mambamos" \
                and not config.adapt.enabled:
            # Its files go with the integrator's, removed before the folder is moved.
            process = start_labeler_process(view, config.labeler, out / ".scans" / "labels",
                                            draws=config.output.picture)
            if process is not None:
                stack.enter_context(process)
        return _build_stages(view, config, out, progress, run_id, process, times)


def _build_stages(view, config: BuildConfig, out: Path, progress: bool, run_id: str,
                  process: LabelerProcess | None, times: StageTimer) -> dict:
    """The stages of ``_build``; with ``process`` the MOS labels come from that process."""
    labeler = make_labeler(config.labeler) if process is None else LabelsLater(config.labeler)
    if labeler.needs_labels and not view.has_labels:
        raise DataError(view.path, f"the {labeler.name} labeler needs ground-truth labels")
    registration: dict = {}
    with times("poses"):
        poses, mos_poses, pose_source = resolve_poses(view, _poses_beside(config.poses, process),
                                                      progress, process.put if process else None,
                                                      registration)
    if process is not None:
        process.close()
        process.check()
    if len(poses) != len(view):
        raise DataError(view.path, f"{len(poses)} poses for {len(view)} frames")
    # Everything downstream works in the local frame (small float32 coordinates).
    with times("derive"):  # settings from the drive, into config.yaml
        ground = GroundSegmenter(config.ground) if config.ground.enabled else None
        facts = drive_facts(view, poses, config.derived.samples, ground,
                            config.derived.ground_pairs)
        given = given_fields(config.integrator)  # what the user set, before derivation
        config = config.model_copy(update={"integrator": derived_integrator(
            config.integrator, facts, config.derived, given)})
    origin = local_origin(poses)
    poses, mos_poses = shifted(poses, origin), shifted(mos_poses, origin)
    threshold = float(logit(np.array([config.labeler.threshold]))[0])
    integrator_config = config.integrator
    if config.labeler.name != "mambamos" and "ground.mos_margin" not in given:
        # The margin is for a network's doubt; the oracle's labels are the truth.
        integrator_config = integrator_config.model_copy(update={
            "ground": integrator_config.ground.model_copy(update={"mos_margin": 0.0})})
    if pose_source != "ground-truth":
        integrator_config = integrator_config.model_copy(
            update={"pose_error": integrator_config.estimated_pose_error})
    adaptation = None
    if config.adapt.enabled:
        with times("adapt"):
            adaptation = _adapt(view, poses, mos_poses, config, integrator_config, out, progress)
        labeler = make_labeler(config.labeler.model_copy(update={"weights": adaptation.weights}))
    with _scan_store(out) as work:
        integrator = VoxelMapIntegrator(integrator_config, work, mos_threshold=threshold)
        kept = KeptPoints(work / "kept")
        timestamps, labelled = _integrate(view, poses, mos_poses, labeler, integrator, times,
                                          progress, kept, ground)
        with times("write poses"):  # now, while the labeler process labels beside us
            outputs.write_poses(out, poses, timestamps)
        if config.integrator.use_free_space:
            if process is not None:
                process.check()
            with times("free space"), tqdm(total=len(view), desc="free space", unit="scan",
                                          disable=not progress) as bar:
                helper = process if config.pipeline.share_free_space else None
                integrator.integrate_free_space(bar, helper=helper)
        if process is not None:
            _collect_labels(process, integrator, times, progress)
        result = integrator.streamed()  # read back scan by scan by every consumer below
        if config.output.picture:  # first: the labeler process draws it while we write
            with times("picture"):
                _picture(out, result, poses, config.output.picture_points, process)
        scores = None
        if labelled:  # labels on some frames only: score the labelled ones
            with times("metrics"), working("scoring the map by the labels", progress):
                # The static map by voxels, not in a k-d tree, area by area (spilled to
                # the work folder): memory follows one area.
                scores = score_streamed(result, integrator.index, integrator_config.voxel_size,
                                        scan_truth(integrator, labelled),
                                        work_dir=integrator.work_dir)
        with times("write"):
            chunks = _labelled(out, integrator, kept) if config.output.labels else None
            outputs.write_maps(out, result, [f"run_id {run_id}", *origin_comments(origin)],
                               chunks)
            if config.output.format == "dynamicmap":
                outputs.write_dynamicmap_output(out, result, config.output.method_name)
            write_config(config, out / "config.yaml")
        if process is not None:
            _finish_labeler(process, times)
    report = make_report(result, len(view), scores, dict(times), labeler=labeler.name,
                         cpu_seconds={k: round(v, 3) for k, v in times.cpu.items()},
                         timeline=times.timeline(),
                         labeler_process=process is not None,
                         pose_source=pose_source, free_space_pose_error=integrator_config.pose_error,
                         held_out_every=integrator_config.holdout_every,
                         guard=integrator_config.guard.enabled,
                         sequence=str(view.path), labelled_frames=len(labelled),
                         frame_range=[view.frames.start, view.frames.stop], run_id=run_id,
                         dropped_points=kept.dropped - view.total_cropped,
                         ego_returns_cropped=view.total_cropped,
                         ego_crop=view.summary(), drive=facts, input_points=kept.points,
                         map_origin=origin.tolist(),
                         map_frame="local: the input frame minus map_origin (maps, poses.txt)")
    if registration:
        report["registration"] = registration
    if adaptation is not None:
        report.update(adapted_weights=adaptation.weights.name, adapted_card=adaptation.card.name,
                      adaptation={key: adaptation.summary.get(key) for key in (
                          "adopted", "reason", "steps", "seconds", "pseudo_labels")})
    write_report(out, report)
    return report


def _poses_beside(config, process: LabelerProcess | None):
    """The poses settings with KISS-ICP's threads on the cores the labeler process leaves free
    (when they are left to KISS-ICP: 0). A second thread on a core that labels costs more CPU
    than it gives: on 2 cores KISS-ICP on one thread took 0.14 CPU s a scan, on two 0.17,
    and both 0.2-0.3 s of wall (a loaded machine); the labeler then has its core."""
    odometry = config.chain.odometry
    if process is None or odometry.max_num_threads != 0:
        return config
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    threads = max(1, (cores or 1) - 1)
    chain = config.chain.model_copy(update={
        "odometry": odometry.model_copy(update={"max_num_threads": threads})})
    return config.model_copy(update={"chain": chain})


def _adapt(view, poses, mos_poses, config: BuildConfig, integrator_config, out: Path, progress: bool):
    """Self-adaptation of the labeler's weights to this drive, written into the (work) folder."""
    from staticmap.adapt.run import adapt_sequence

    if config.labeler.name != "mambamos":
        raise DataError(view.path, f"--adapt adapts MambaMOS weights; the labeler is "
                        f"{config.labeler.name!r}")
    adapt = config.adapt
    if config.labeler.weights is not None:  # adapt the weights the build would label with
        adapt = adapt.model_copy(update={"init": str(config.labeler.weights)})
    adapt = adapt.model_copy(update={"threads": config.labeler.threads})
    return adapt_sequence(view, poses, mos_poses, out / adapt.weights_name, adapt,
                          integrator_config, progress, work_dir=out)


@contextmanager
def _scan_store(out: Path):
    """The integrator's per-scan files: inside the work folder, removed before it is moved."""
    import shutil

    work = out / ".scans"
    try:
        yield work
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _collect_labels(process: LabelerProcess, integrator: VoxelMapIntegrator,
                    times: StageTimer, progress: bool = True) -> None:
    """The labeler process's log-odds into the integrator; its own seconds into ``times``."""
    bar = tqdm(total=len(integrator.scans), desc="MOS labels", unit="scan", disable=not progress)
    with times("label wait"), bar:  # the part of the labelling that nothing else overlapped
        for position, log_odds in process.results(len(integrator.scans)):
            integrator.set_log_odds(integrator.scans[position], log_odds)
            bar.update(1)
    if "free space" in times:  # the free-space pass waited for the labeler to end its share
        times["free space"] -= process.waited
        times["label wait"] += process.waited


def _picture(out: Path, result, poses: np.ndarray, max_points: int,
             process: LabelerProcess | None) -> None:
    """report.png: drawn by the labeler process when there is one (it has nothing else left
    to do), else here."""
    from staticmap.pipeline.picture import plot_raster_panels

    panels = report_panels(result, poses, max_points)
    if process is None:
        plot_raster_panels(panels, out / "report.png")
    else:
        process.draw(plot_raster_panels, panels, out / "report.png")


def _labelled(out: Path, integrator: VoxelMapIntegrator, kept: KeptPoints):
    """The map's chunks, each scan's .label file written on the way (one read of the store
    and one decision a scan for both)."""
    for index, chunk, moving in integrator.labelled_chunks():
        # One entry per input point: dropped (NaN) points get label 0, unlabeled.
        labels = outputs.scan_label_ids(moving)
        outputs.write_scan_labels(out, index, kept.per_input_point(index, labels))
        yield chunk


def _finish_labeler(process: LabelerProcess, times: StageTimer) -> None:
    """Wait for the labeler process's last task (the picture) and end it; its own seconds
    into ``times``."""
    with times("picture wait"):  # the part of the drawing that the writes did not overlap
        seconds = process.finish()
    times.spans.pop("label", None)  # the build's own: pulling scans past LabelsLater
    for stage in ("label", "free space, labeler process", "picture, labeler process"):
        if stage in seconds:
            times[stage], times.cpu[stage] = seconds[stage], seconds[f"{stage} cpu"]
            name = stage if stage.endswith("labeler process") else f"{stage}, labeler process"
            times.span(name, *seconds[f"{stage} span"])


def _integrate(view, poses, mos_poses, labeler, integrator, times, progress, kept: KeptPoints,
               ground: GroundSegmenter | None = None) -> tuple[np.ndarray, set[int]]:
    """Read, label (windows posed with ``mos_poses``) and insert every scan (with ``poses``;
    its ground points found by ``ground``).

    Returns the timestamps and the indices of the scans that had ground-truth labels."""
    timestamps = np.zeros(len(view))
    with_labels: set[int] = set()

    def posed_scans():
        for k in range(len(view)):
            with times("read"):
                scan = view[k]
            timestamps[k] = scan.timestamp
            yield scan, mos_poses[k]

    labelled = labeler.label(posed_scans())
    bar = tqdm(total=len(view), desc="integrate", unit="scan", disable=not progress)
    with bar:
        for k in range(len(view)):
            with times("label"):
                scan, log_odds = next(labelled)
            with times("integrate"):
                pose = poses[k]
                moving_gt = None if scan.labels is None else is_moving(scan.labels)
                if moving_gt is not None:
                    with_labels.add(scan.index)
                kept.add(scan)
                world = scan.world_points(pose)
                check_in_grid(world, integrator.config.voxel_size, scan.source or view.path,
                              scan.index)
                on_ground = near = None
                if ground is not None:
                    on_ground = ground(scan.points)
                    near = ground.near_ground(scan.points, on_ground)
                integrator.add_scan(scan.index, world, pose[:3, 3], log_odds, scan.intensity,
                                    moving_gt, scan.timestamp, on_ground, near)
            bar.update(1)
    times["label"] -= times.get("read", 0.0)  # reading happens inside the labeler's pull
    return timestamps, with_labels
