"""The build: sequence -> poses -> moving beliefs -> voxel map -> outputs and ghost report.

``build_static_map(sequence, config, out)`` runs every step (``Build.run`` lists them) and
returns the report dict.
Ground truth for SA/DA is every scan's points in the map's own frame (built with the same
poses the map uses), so pose error does not count against the integrator.
"""

from __future__ import annotations

import uuid
from contextlib import ExitStack, contextmanager
from pathlib import Path

import numpy as np
from tqdm import tqdm

from mambamos.labels import is_moving
from staticmap.config import write_config
from staticmap.crop.ego import cropped_view
from staticmap.errors import DataError
from staticmap.integrator import VoxelMapIntegrator
from staticmap.kept_points import KeptPoints
from staticmap.labelers import logit, make_labeler
from staticmap.labelers.preflight import check_labeler
from staticmap.local_frame import check_in_grid, local_origin, origin_comments, shifted
from staticmap.output_folder import output_folder
from staticmap.pipeline import outputs
from staticmap.pipeline.config import BuildConfig
from staticmap.pipeline.derived import drive_facts
from staticmap.pipeline.effective import after_poses, before_poses
from staticmap.pipeline.files import FILES
from staticmap.pipeline.ground import GroundSegmenter, derived_ground
from staticmap.pipeline.inputs import FrameRange, parse_frames, resolve_poses
from staticmap.pipeline.report import make_report, report_panels, write_report
from staticmap.pipeline.scoring import scan_truth, score_streamed
from staticmap.pipeline.stages import PAUSE_ENV, StageTimer  # noqa: F401 (the crash tests)
from staticmap.pipeline.worker import BuildWorker, LabelsLater, start_worker
from staticmap.progress import working


def build_static_map(
    sequence,
    config: BuildConfig | None,
    out: str | Path,
    frames: str | None = None,
    progress: bool = True,
    overwrite: bool = False,
) -> dict:
    """Build the clean static map of ``sequence`` into ``out``; returns the report.

    The run is written in a work folder beside ``out`` and moved into place when complete,
    so a failed or killed build leaves the previous result (or nothing). A non-empty ``out``
    is refused unless ``overwrite`` (which replaces the whole folder)."""
    config = config or BuildConfig()
    out = Path(out)
    run_id = uuid.uuid4().hex
    check_labeler(config.labeler)  # a wrong weights file or device fails now, not after the poses
    inputs = [sequence.path, config.labeler.weights if config.labeler.name == "mambamos" else None]
    with output_folder(
        out, overwrite=overwrite, inputs=inputs, command="build", run_id=run_id
    ) as work:
        report = _build(sequence, config, work, frames, progress, run_id)
        with StageTimer()("move"):
            pass  # the stage marker of the crash tests: complete, not yet in place
    return report


def _build(
    sequence, config: BuildConfig, out: Path, frames: str | None, progress: bool, run_id: str
) -> dict:
    """Crop, start the worker, run every step, writing into the (work) folder ``out``."""
    times = StageTimer()  # before the worker: the timeline starts with the build
    with times("crop"):  # odometry, MOS and the map all read the cropped scans
        view = cropped_view(FrameRange(sequence, parse_frames(frames, len(sequence))), config.crop)
        # Settings from the data, once: they go into the effective config.yaml.
        config = config.model_copy(update={"ground": derived_ground(config.ground, view)})
    with ExitStack() as stack:  # stops the worker however the build ends
        worker = None
        # Self-adaptation needs the poses before any label, so it labels in this process.
        if (
            config.pipeline.labeler_process
            and config.labeler.name == "mambamos"
            and not config.adapt.enabled
        ):
            # Its files go with the integrator's, removed before the folder is moved.
            worker = start_worker(
                view, config.labeler, out / ".scans" / "labels", draws=config.output.picture
            )
            if worker is not None:
                stack.enter_context(worker)
        config = before_poses(config, with_worker=worker is not None)
        return Build(view, config, out, progress, run_id, worker, times).run()


class Build:
    """One build, step by step: ``run`` lists the steps in order, as kiss-icp's
    ``OdometryPipeline.run`` does; each step leaves what it made on the instance. With a
    ``worker`` the MOS labels, a share of the free space and the picture come from it."""

    def __init__(
        self,
        view,
        config: BuildConfig,
        out: Path,
        progress: bool,
        run_id: str,
        worker: BuildWorker | None,
        times: StageTimer,
    ):
        self.view, self.config, self.out, self.progress = view, config, out, progress
        self.run_id, self.worker, self.times = run_id, worker, times
        self.labeler = (
            make_labeler(config.labeler) if worker is None else LabelsLater(config.labeler)
        )
        if self.labeler.needs_labels and not view.has_labels:
            raise DataError(view.path, f"the {self.labeler.name} labeler needs ground-truth labels")
        self.registration: dict = {}
        self.adaptation = None
        self.scores = None

    def run(self) -> dict:
        self.poses()
        self.derive()
        self.adapt()
        with self.scan_store():
            self.integrate()
            self.free_space()
            self.labels()
            self.picture()
            self.score()
            self.write()
        return self.report()

    def poses(self) -> None:
        """Poses of every scan (the map's and the MOS windows'), sent to the worker as they come."""
        view, worker = self.view, self.worker
        with self.times("poses"):
            self.map_poses, self.mos_poses, self.pose_source = resolve_poses(
                view,
                self.config.poses,
                self.progress,
                worker.put if worker else None,
                self.registration,
            )
        if worker is not None:
            worker.close()
            worker.check()
        if len(self.map_poses) != len(view):
            raise DataError(view.path, f"{len(self.map_poses)} poses for {len(view)} frames")

    def derive(self) -> None:
        """The settings the drive decides (into config.yaml); the local frame of the map."""
        config = self.config
        with self.times("derive"):
            self.ground = GroundSegmenter(config.ground) if config.ground.enabled else None
            self.facts = drive_facts(
                self.view,
                self.map_poses,
                config.derived.samples,
                self.ground,
                config.derived.ground_pairs,
            )
            refinement = self.registration.get("refinement") or {}
            # given poses keep d_p of the ground truth unless their refinement was taken
            residual = (
                refinement.get("residual_after_cm") if refinement.get("applied", True) else None
            )
            self.config = after_poses(config, self.facts, self.pose_source, residual)
        # Everything downstream works in the local frame (small float32 coordinates).
        self.origin = local_origin(self.map_poses)
        self.map_poses = shifted(self.map_poses, self.origin)
        self.mos_poses = shifted(self.mos_poses, self.origin)

    def adapt(self) -> None:
        """Self-adaptation of the labeler's weights to this drive (``adapt.enabled``)."""
        config = self.config
        if not config.adapt.enabled:
            return
        from staticmap.adapt.run import adapt_sequence

        if config.labeler.name != "mambamos":
            raise DataError(
                self.view.path,
                f"--adapt adapts MambaMOS weights; the labeler is {config.labeler.name!r}",
            )
        with self.times("adapt"):
            self.adaptation = adapt_sequence(
                self.view,
                self.map_poses,
                self.mos_poses,
                self.out / config.adapt.weights_name,
                config.adapt,
                config.integrator,
                self.progress,
                work_dir=self.out,
            )
        self.labeler = make_labeler(
            config.labeler.model_copy(update={"weights": self.adaptation.weights})
        )

    @contextmanager
    def scan_store(self):
        """The integrator's per-scan files: inside the work folder, removed before it is moved."""
        import shutil

        work = self.out / ".scans"
        threshold = float(logit(np.array([self.config.labeler.threshold]))[0])
        self.integrator = VoxelMapIntegrator(self.config.integrator, work, mos_threshold=threshold)
        self.kept = KeptPoints(work / "kept")
        try:
            yield work
        finally:
            shutil.rmtree(work, ignore_errors=True)

    def integrate(self) -> None:
        """Read, label (windows posed with the MOS poses) and insert every scan; poses.txt."""
        self.timestamps, self.labelled = _integrate(
            self.view,
            self.map_poses,
            self.mos_poses,
            self.labeler,
            self.integrator,
            self.times,
            self.progress,
            self.kept,
            self.ground,
        )
        with self.times("write poses"):  # now, while the worker labels beside us
            outputs.write_poses(self.out, self.map_poses, self.timestamps)

    def free_space(self) -> None:
        """The rays' free space (``integrator.use_free_space``), shared with the worker."""
        if not self.config.integrator.use_free_space:
            return
        if self.worker is not None:
            self.worker.check()
        helper = self.worker if self.config.pipeline.share_free_space else None
        with (
            self.times("free space"),
            tqdm(
                total=len(self.view), desc="free space", unit="scan", disable=not self.progress
            ) as bar,
        ):
            self.integrator.integrate_free_space(bar, helper=helper)

    def labels(self) -> None:
        """The worker's log-odds into the integrator; the map, read back scan by scan."""
        if self.worker is not None:
            integrator = self.integrator
            bar = tqdm(
                total=len(integrator.scans),
                desc="MOS labels",
                unit="scan",
                disable=not self.progress,
            )
            with self.times("label wait"), bar:  # the labelling nothing else overlapped
                for position, log_odds in self.worker.results(len(integrator.scans)):
                    integrator.set_log_odds(integrator.scans[position], log_odds)
                    bar.update(1)
        self.result = self.integrator.streamed()  # every consumer below reads it scan by scan

    def picture(self) -> None:
        """report.png: drawn by the worker when there is one (it has nothing else left to
        do), else here."""
        if not self.config.output.picture:
            return
        from staticmap.pipeline.picture import plot_raster_panels

        with self.times("picture"):
            panels = report_panels(self.result, self.map_poses, self.config.output.picture_points)
            path = self.out / FILES["picture"]
            if self.worker is None:
                plot_raster_panels(panels, path)
            else:
                self.worker.draw(plot_raster_panels, panels, path)

    def score(self) -> None:
        """SA/DA against the ground-truth labels, where the scans have them."""
        if not self.labelled:  # labels on some frames only: score the labelled ones
            return
        integrator = self.integrator
        with self.times("metrics"), working("scoring the map by the labels", self.progress):
            # The static map by voxels, not in a k-d tree, area by area (spilled to the work
            # folder): memory follows one area.
            self.scores = score_streamed(
                self.result,
                integrator.index,
                self.config.integrator.voxel_size,
                scan_truth(integrator, self.labelled),
                work_dir=integrator.work_dir,
            )

    def write(self) -> None:
        """The maps, the labels (on the way) and the effective config.yaml."""
        config, out = self.config, self.out
        with self.times("write"):
            chunks = (
                labelled_chunks(out, self.integrator, self.kept) if config.output.labels else None
            )
            outputs.write_maps(
                out, self.result, [f"run_id {self.run_id}", *origin_comments(self.origin)], chunks
            )
            if config.output.format == "dynamicmap":
                outputs.write_dynamicmap_output(out, self.result, config.output.method_name)
            write_config(config, out / FILES["config"])

    def report(self) -> dict:
        """report.json, once the worker has ended (its times merged into the build's)."""
        times, worker, view, config = self.times, self.worker, self.view, self.config
        worker_seconds = None
        if worker is not None:
            with times("picture wait"):  # the drawing that the writes did not overlap
                worker_seconds = worker.finish()
        times.merge_worker(worker_seconds, worker.waited if worker is not None else 0.0)
        integrator_config = config.integrator
        report = make_report(
            self.result,
            len(view),
            self.scores,
            dict(times),
            labeler=self.labeler.name,
            cpu_seconds={k: round(v, 3) for k, v in times.cpu.items()},
            timeline=times.timeline(),
            labeler_process=worker is not None,
            pose_source=self.pose_source,
            free_space_pose_error=integrator_config.pose_error,
            held_out_every=integrator_config.holdout_every,
            guard=integrator_config.guard.enabled,
            sequence=str(view.path),
            labelled_frames=len(self.labelled),
            frame_range=[view.frames.start, view.frames.stop],
            run_id=self.run_id,
            dropped_points=self.kept.dropped - view.total_cropped,
            ego_returns_cropped=view.total_cropped,
            ego_crop=view.summary(),
            drive=self.facts,
            input_points=self.kept.points,
            map_origin=self.origin.tolist(),
            map_frame="local: the input frame minus map_origin (maps, poses.txt)",
        )
        if self.registration:
            report["registration"] = self.registration
        if self.adaptation is not None:
            adaptation = self.adaptation
            report.update(
                adapted_weights=adaptation.weights.name,
                adapted_card=adaptation.card.name,
                adaptation={
                    key: adaptation.summary.get(key)
                    for key in ("adopted", "reason", "steps", "seconds", "pseudo_labels")
                },
            )
        write_report(self.out, report)
        return report


def labelled_chunks(out: Path, integrator: VoxelMapIntegrator, kept: KeptPoints):
    """The map's chunks, each scan's .label file written on the way (one read of the store
    and one decision a scan for both)."""
    for index, chunk, moving in integrator.labelled_chunks():
        # One entry per input point: dropped (NaN) points get label 0, unlabeled.
        labels = outputs.scan_label_ids(moving)
        outputs.write_scan_labels(out, index, kept.per_input_point(index, labels))
        yield chunk


def _integrate(
    view,
    poses,
    mos_poses,
    labeler,
    integrator,
    times,
    progress,
    kept: KeptPoints,
    ground: GroundSegmenter | None = None,
) -> tuple[np.ndarray, set[int]]:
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
                check_in_grid(
                    world, integrator.config.voxel_size, scan.source or view.path, scan.index
                )
                on_ground = near = None
                if ground is not None:
                    on_ground = ground(scan.points)
                    near = ground.near_ground(scan.points, on_ground)
                integrator.add_scan(
                    scan.index,
                    world,
                    pose[:3, 3],
                    log_odds,
                    scan.intensity,
                    moving_gt,
                    scan.timestamp,
                    on_ground,
                    near,
                )
            bar.update(1)
    return timestamps, with_labels
